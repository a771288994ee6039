"""The assembled actuator against its components co-simulated, and Co-Simulation against Model Exchange."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu
from cosim import assembly
from cosim.blocks import Sine
from cosim.fmu_block import FMUBlock
from cosim.master import Master

LINE = {"line_length": 5.0, "line_segments": 10}  # the line FMU's names; both lines of the actuator get them
ACTUATOR = {f"line_{side}_{k[len('line_'):]}": v for side in "ab" for k, v in LINE.items()}
COMPARED = {"p_valve_a": "line_a.port_a.p", "p_valve_b": "line_b.port_a.p", "p_chamber_a": "chamber_a.port.p",
            "p_chamber_b": "chamber_b.port.p", "x_piston": "cylinder.flange.s", "F_load": "cylinder.F_load",
            "mdot_valve_a": "valve.port_a.m_flow", "mdot_chamber_b": "line_b.port_b.m_flow"}


def cosimulated_gaps(fine, stop=0.3):
    """Largest |assembled - components| / span of each compared signal, both co-simulated at step `fine` (s)."""
    m = Master()
    m.add(Sine(amplitude=0.6, frequency_hz=4.0), "u")
    assembly.add_components(m, fmu, fine, LINE)
    m.connect("u.y", assembly.COMMAND)
    parts = m.run(stop, fine, progress=False)
    m.terminate()

    a = Master()
    a.add(Sine(amplitude=0.6, frequency_hz=4.0), "u")
    a.add(FMUBlock("actuator", fmu("actuator"), parameters=ACTUATOR, step_size=fine), "actuator")
    a.connect("u.y", "actuator.u")
    whole = a.run(stop, fine, progress=False)
    a.terminate()
    gaps = {}
    for ours, theirs in COMPARED.items():
        x, y = whole[f"actuator.{ours}"].values, parts[theirs].values
        assert np.ptp(x) > 0
        gaps[ours] = np.max(np.abs(x - y)) / np.ptp(x)
    return gaps


def test_components_cosimulated_converge_to_the_assembled_fmu():
    """Issue 9: the components co-simulated converge to the assembled FMU at first order in the communication
    step (one step of lag per FMU in the chain valve -> line -> chamber): measured gaps 6.5e-4 / 3.2e-4 / 1.6e-4 of
    the span at 4e-5 / 2e-5 / 1e-5 s (before the vertex-centred inlet node they levelled off at ~1e-3 of
    p_chamber_a and 2e-3 of x_piston). Asserted: the gap halves with the step, and is < 1e-3 of the span at 2e-5 s."""
    coarse, fine = cosimulated_gaps(4e-5), cosimulated_gaps(2e-5)
    for name in COMPARED:
        assert fine[name] < 1e-3, (name, fine[name])
        assert 1.6 < coarse[name] / fine[name] < 2.5, (name, coarse[name], fine[name])


@pytest.mark.parametrize("cs_tolerance, bound, length", [(1e-8, 1e-4, 5.0), (1e-6, 1e-2, 2.0), (1e-6, 1e-2, 5.0),
                                                       (1e-6, 1e-2, 10.0)])
def test_co_simulation_and_model_exchange_agree(cs_tolerance, bound, length):
    """CVode on the ME interface at rtol 1e-9 is the reference. The embedded solver meets 1e-4 of the signal
    span at tolerance 1e-8 and 1 % at its default 1e-6 (measured 0.75 %, on the lightly damped B side)."""
    names = ["p_valve_a", "p_chamber_a", "p_chamber_b", "x_piston", "F_load"]
    kwargs = dict(stop_time=0.5, output_interval=1e-3, output=names)
    start = {"u": 0.4, "line_a_segments": 10, "line_b_segments": 10, "line_a_length": length, "line_b_length": length}
    me = simulate_fmu(fmu("actuator"), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-9,
                      start_values=start, **kwargs)
    cs = simulate_fmu(fmu("actuator"), fmi_type="CoSimulation", start_values={**start, "solver_tolerance": cs_tolerance},
                      **kwargs)
    assert np.allclose(me["time"], cs["time"])
    for name in names:
        span = np.ptp(cs[name])
        assert span > 0
        assert np.max(np.abs(me[name] - cs[name])) < bound * span, name
