// Running dvio's system on a dataset folder. Bound once the system library (vio/) exists;
// until then the module says so.
#include "bindings.h"

namespace dvio::python {

void BindSystem(py::module_& m) { m.attr("HAS_SYSTEM") = false; }

}  // namespace dvio::python
