"""package.python_import: `import dvio` from the install prefix given as argv[1] works and
is the installed copy; a small graph with a Python factor is checked and solved."""
import pathlib
import sys

import numpy as np

import dvio

prefix = pathlib.Path(sys.argv[1]).resolve()
where = pathlib.Path(dvio.__file__).resolve()
assert prefix in where.parents, f"imported {where}, not from {prefix}"
assert pathlib.Path(dvio._core.__file__).resolve().parent == where.parent


def pull(this, values, jacobians):   # r = x - [1, 2, 3]
    if jacobians is not None:
        jacobians[0] = np.eye(3)
    return values[dvio.V(0)] - np.array([1.0, 2.0, 3.0])


factor = dvio.CustomFactor(dvio.NoiseModel.isotropic(3, 0.1), [dvio.V(0)], pull, [3])
values = dvio.Values()
values.insert(dvio.V(0), np.zeros(3))
assert dvio.check_jacobians(factor, values).ok
graph = dvio.FactorGraph()
graph.add(factor)
result, summary = dvio.optimize(graph, values)
assert summary.converged and np.allclose(result[dvio.V(0)], [1, 2, 3], atol=1e-8)
print(f"dvio {dvio.__version__} from {where.parent}")
print("python_import: ok")
