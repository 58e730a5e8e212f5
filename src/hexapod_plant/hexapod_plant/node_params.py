"""The plant node's parameters as data (no rclpy): name, default, description and the
descriptor keywords of :func:`hexapod_ros.params.declare`, in declaration order.

Every one is read-only (the node declares them so). The geometry group
(``geometry.*``) and the gate's ``lockstep.expected_subscribers`` are declared by
their own helpers.
"""
from __future__ import annotations

from .command_hold import HOLDS
from .plant_loop import CLOCK_MODES

_RANGE_S = dict(min_value=0.0, max_value=60.0)
PARAMS = (   # (name, default, description, descriptor keywords)
    ('control_period_s', 0.002, 'Control period (s).', dict(min_value=1e-4, max_value=0.1)),
    ('clock_mode', 'realtime', 'How time advances.', dict(choices=CLOCK_MODES)),
    ('scenario_file', '', 'Scenario YAML (plant:, disturbance:, seed:); overrides profile/disturbance/seed.', {}),
    ('profile', 'paper', 'Plant profile of config/plant.yaml.', dict(choices=('paper', 'realistic'))),
    ('disturbance', 'none', 'Disturbance name of config/plant.yaml (none, paper, payload_step, random).', {}),
    ('seed', 0, 'Sensor-noise seed.', dict(min_value=0)),
    ('duration_s', 0.0, 'Stop stepping after this time; 0 = never (s).', dict(min_value=0.0)),
    ('exit_at_end', True, 'With duration_s > 0: shut the node down after the last step.', {}),
    ('command_timeout_periods', 3, 'Realtime: a command older than this many periods is stale.',
     dict(min_value=1, max_value=1000)),
    ('realtime.command_hold', 'arrival', 'Realtime: a command holds from its arrival (arrival) or from the '
     'next timer tick (tick).', dict(choices=HOLDS)),
    ('realtime.max_catch_up_periods', 10, 'Realtime: after a late tick integrate up to this many due periods '
     'at once (0: one period per tick, simulated time falls behind).', dict(min_value=0, max_value=1000)),
    ('command_writer', 'controller_node', 'The controller this plant is bound to: ValveCommands from any other '
     'writer are refused and counted (a relative name is in this node\'s namespace; empty: any writer).', {}),
    ('publish_truth', True, 'Publish /hexapod/plant/truth.', {}),
    ('lockstep.required_subscribers', ['/hexapod/leg_state:1'],
     'Lockstep start gate: "topic:count" subscribers that must exist.', {}),
    ('lockstep.start_delay_s', 0.5, 'Lockstep: wait this long after the gate opens (s).', _RANGE_S),
    ('realtime.required_subscribers', [''], 'Realtime start gate: the clock starts once these "topic:count" '
     'subscribers and a ValveCommand publisher exist, plus realtime.start_delay_s (empty: at once).', {}),
    ('realtime.start_delay_s', 0.5, 'Realtime: wait this long after the start gate opens (s).', _RANGE_S),
    ('realtime.wait_for_ready', [''], 'Realtime start gate: also wait for an announcement (latched) on each of '
     'these topics: the controller\'s and the kinematics node\'s once DDS matched their writers to the '
     'readers they expect, the recorder\'s once it matched every writer it records (the realtime writers '
     'keep no history for a late reader).', {}),
)
