// dvio._core: the compiled part of the `dvio` Python package (python/dvio/__init__.py
// re-exports it and adds the pure-Python helpers).
#include "bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "dvio compiled core (use `import dvio`)";
  dvio::python::BindGeometry(m);
  dvio::python::BindGraph(m);
  dvio::python::BindFactors(m);
  dvio::python::BindSolvers(m);
  dvio::python::BindIoEval(m);
  dvio::python::BindSystem(m);
}
