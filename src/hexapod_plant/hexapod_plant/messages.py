"""The plant's samples as messages: :class:`~.plant.Measurement` to ``LegState`` and
:class:`~.plant.TrueState` to ``PlantTruth`` (conversion only, for :mod:`.plant_node`)."""
from __future__ import annotations

from hexapod_msgs.msg import LegState, PlantTruth


def leg_state(k: int, m, q0_m: float, writer: str) -> LegState:
    """Step ``k``'s measurement ``m`` (leg lengths to strokes: minus ``q0_m``, m), frame ``base``;
    the stamp and ``command_offset_s`` are the node's to set."""
    msg = LegState(sequence=k, writer=writer, stroke_m=m.leg_length_m - q0_m,
                   cap_pressure_pa=m.cap_pressure_pa, rod_pressure_pa=m.rod_pressure_pa,
                   load_force_n=m.load_force_n, supply_pressure_pa=float(m.supply_pressure_pa))
    msg.header.frame_id = 'base'
    return msg


def plant_truth(header, k: int, s) -> PlantTruth:
    """Step ``k``'s true state ``s`` with the LegState's ``header``."""
    return PlantTruth(header=header, sequence=k, pose=s.pose, twist=s.twist, stroke_m=s.stroke_m,
                      stroke_velocity_m_s=s.stroke_velocity_m_s, cap_pressure_pa=s.cap_pressure_pa,
                      rod_pressure_pa=s.rod_pressure_pa, load_force_n=s.load_force_n,
                      disturbance_n=s.disturbance_n)
