"""Our symbolic Whipple bicycle against Meijaard et al. (2007), Proc. R. Soc. A 463, Table 2."""
from __future__ import annotations

import numpy as np
import pytest

from nohands.analysis.stability import Linearization, eigenvalues_vs_speed
from nohands.parameters import load_parameters

# Meijaard et al. 2007, Table 2: eigenvalues at v = 0, 1, ..., 10 m/s (four per speed).
TABLE_2 = {
    0: [5.53094371765393, 3.13164324790656, -3.13164324790656, -5.53094371765393],
    1: [3.52696170990070 + 0.807740275199300j, 3.52696170990070 - 0.807740275199300j,
        -3.13423125066578, -7.11008014637442],
    2: [2.68234517512745 + 1.68066296590675j, 2.68234517512745 - 1.68066296590675j,
        -3.07158645641514, -8.67387984831735],
    3: [1.70675605663975 + 2.31582447384325j, 1.70675605663975 - 2.31582447384325j,
        -2.63366137253667, -10.3510146724592],
    4: [0.413253315211250 + 3.07910818603206j, 0.413253315211250 - 3.07910818603206j,
        -1.42944427361326, -12.1586142657645],
    5: [-0.775341882195850 + 4.46486771378823j, -0.775341882195850 - 4.46486771378823j,
        -0.322866429004090, -14.0783896927982],
    6: [-1.52644486584142 + 5.87673060598709j, -1.52644486584142 - 5.87673060598709j,
        -0.00406690076970000, -16.0853712309803],
    7: [-2.13875644258362 + 7.19525913329805j, -2.13875644258362 - 7.19525913329805j,
        0.102681705747660, -18.1578846612526],
    8: [-2.69348683581097 + 8.46037971396931j, -2.69348683581097 - 8.46037971396931j,
        0.143278797657130, -20.2794089439457],
    9: [-3.21675402252485 + 9.69377351531791j, -3.21675402252485 - 9.69377351531791j,
        0.157901840309170, -22.4378855904086],
    10: [-3.72016840437287 + 10.9068113947629j, -3.72016840437287 - 10.9068113947629j,
         0.161053386531720, -24.6245963501740],
}
WEAVE, CAPSIZE = 4.29238253634111, 6.02426201538837  # Meijaard et al. 2007, section 5


@pytest.fixture(scope="module")
def benchmark(models, data_path):
    parameters = load_parameters("Benchmark", None)
    model = models("bicycle")
    return Linearization(model, model.values(parameters), parameters.benchmark["lam"])


@pytest.mark.parametrize("speed", sorted(TABLE_2))
def test_table_2_eigenvalues(benchmark, speed):
    ours = np.sort_complex(benchmark.eigenvalues(float(speed)))
    assert benchmark.states == ["roll", "steer", "roll_rate", "steer_rate"]
    np.testing.assert_allclose(ours, np.sort_complex(np.array(TABLE_2[speed])), rtol=0,
                               atol=1e-8)


def test_weave_and_capsize_speeds(benchmark):
    result = eigenvalues_vs_speed(benchmark, np.linspace(0.0, 10.0, 21))
    assert abs(result.weave_speed - WEAVE) <= 1e-7
    assert abs(result.capsize_speed - CAPSIZE) <= 1e-7
    assert len(result.stable_speeds) == 1
    assert np.allclose(result.stable_speeds[0], (WEAVE, CAPSIZE), atol=1e-7)
