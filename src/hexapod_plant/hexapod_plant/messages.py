"""The plant's samples in their wire form: :class:`~.plant.Measurement` to ``LegState`` and
:class:`~.plant.TrueState` to ``PlantTruth`` CDR bytes (:mod:`hexapod_ros.wire`,
conversion only, for :mod:`.plant_node`)."""
from __future__ import annotations

from hexapod_msgs.msg import LegState, PlantTruth
from hexapod_ros.wire import HeaderSample, wire

LEG_STATE = wire(LegState)
PLANT_TRUTH = wire(PlantTruth)


def leg_state(k: int, m, q0_m: float, writer: str, stamp, command_offset_s: float) -> tuple[bytes, object]:
    """Step ``k``'s measurement ``m`` (leg lengths to strokes: minus ``q0_m``, m), frame
    ``base``, stamped ``stamp`` (a builtin_interfaces/Time or its sample); the bytes and
    the header (for the truth of the same step)."""
    header = HeaderSample(stamp, 'base')
    return LEG_STATE.encode(header=header, sequence=k, writer=writer, stroke_m=m.leg_length_m - q0_m,
                            cap_pressure_pa=m.cap_pressure_pa, rod_pressure_pa=m.rod_pressure_pa,
                            load_force_n=m.load_force_n, supply_pressure_pa=float(m.supply_pressure_pa),
                            command_offset_s=command_offset_s), header


def plant_truth(header, k: int, s) -> bytes:
    """Step ``k``'s true state ``s`` with the LegState's ``header``."""
    return PLANT_TRUTH.encode(header=header, sequence=k, pose=s.pose, twist=s.twist, stroke_m=s.stroke_m,
                              stroke_velocity_m_s=s.stroke_velocity_m_s, cap_pressure_pa=s.cap_pressure_pa,
                              rod_pressure_pa=s.rod_pressure_pa, load_force_n=s.load_force_n,
                              disturbance_n=s.disturbance_n)
