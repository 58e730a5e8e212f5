"""System test: the lockstep graph reproduces the offline simulator, step for step.

scripts/graph.sh starts plant, kinematics, controller, trajectory and recorder as real
processes; the bag must hold exactly one message per step on every per-step topic, and
the measured leg strokes must equal those of ``simulate``'s run of the same scenario and
seed to 1e-9 m at every step (so nothing was dropped, doubled or reordered).
"""
from __future__ import annotations

import numpy as np
import pytest

from hexapod_testing import REPO, STEP_TOPICS, bag_sequences, run_graph

pytestmark = [pytest.mark.dds, pytest.mark.system]

DURATION_S = 3.0


@pytest.mark.parametrize('controller', ['ncfs', 'pid'])
def test_lockstep_graph_equals_offline_simulation(controller, ros_env, tmp_path):
    import yaml

    from hexapod_tools.simulate import run_scenario
    from hexapod_tools.report import record_from_bag

    bag = tmp_path / 'bag'
    run, logs = run_graph(['--mode', 'lockstep', '--scenario', 'paper_sim', '--controller', controller,
                           '--duration', str(DURATION_S), '--bag', str(bag)], ros_env, tmp_path / 'logs')
    assert run.returncode == 0, run.stderr[-3000:] + logs

    n = int(round(DURATION_S / 0.002))
    seqs = bag_sequences(bag)
    for topic in STEP_TOPICS:
        assert seqs[topic] == list(range(n + 1)), (
            f'{topic}: {len(seqs[topic])} messages, first {seqs[topic][:3]}, last {seqs[topic][-3:]}')

    graph, _ = record_from_bag(bag)
    scenario = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_sim.yaml').read_text())
    offline, _ = run_scenario(scenario, controller, duration_s=DURATION_S)
    assert offline.stroke_measured_m.shape == (n, 6)
    err = np.abs(graph.stroke_measured_m[:n] - offline.stroke_measured_m)
    assert err.max() <= 1e-9, f'max stroke difference {err.max():.3e} m at step {np.argmax(err.max(axis=1))}'
    np.testing.assert_allclose(graph.valve_input[:n], offline.valve_input, rtol=0, atol=1e-9)
    # The run did something: the platform moved along the reference.
    assert np.ptp(graph.stroke_true_m[:, 0]) > 1e-3
