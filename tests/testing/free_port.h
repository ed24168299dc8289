// A free TCP port on the loopback interface, for tests and benchmarks that
// start servers (no GoogleTest in it).
#ifndef FACETUNE_TESTS_TESTING_FREE_PORT_H_
#define FACETUNE_TESTS_TESTING_FREE_PORT_H_

#include "absl/status/statusor.h"

namespace facetune::testing {

// A port of 127.0.0.1 that was free a moment ago: the kernel picks it for a
// socket bound to port 0, and the socket is closed again. Another process
// can take it before the caller binds it.
absl::StatusOr<int> FreeLoopbackPort();

}  // namespace facetune::testing

#endif  // FACETUNE_TESTS_TESTING_FREE_PORT_H_
