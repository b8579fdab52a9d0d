"""One log sink for many signals: each signal reads back as the port that produced it."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.balance_loop import add_log_sinks, clear_logs, read_logs


def test_signals_of_one_sink_read_back_per_port_in_order():
    builder = DiagramBuilder()
    values = {"a": [1.0, 2.0], "b": [3.0], "c": [4.0, 5.0, 6.0]}
    systems = {}
    for name, value in values.items():
        source = builder.AddSystem(ConstantVectorSource(np.array(value)))
        source.set_name(name)
        systems[name] = source
    table = {"a": ("y0",), "c": ("y0",), "b": ("y0",)}  # not in the sources' order
    add_log_sinks(builder, systems, table, 0.01, key=lambda system, port: f"{system}_{port}")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.05)
    root = simulator.get_context()
    log = read_logs(diagram, root, table, key=lambda system, port: f"{system}_{port}")
    np.testing.assert_allclose(log["time"], np.arange(6) * 0.01, atol=1e-12)
    for name, value in values.items():
        samples = log[f"{name}_y0"]
        assert samples.shape == (6, len(value))
        np.testing.assert_array_equal(samples, np.tile(value, (6, 1)))
    clear_logs(diagram, root)
    assert read_logs(diagram, root, table, key=lambda s, p: f"{s}_{p}")["time"].size == 0
