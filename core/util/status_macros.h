// Small status-propagation macros in the style of Abseil's internal ones.
//
//   RETURN_IF_ERROR(DoThing());
//   ASSIGN_OR_RETURN(Mesh mesh, ReadMesh(path));
//
// Both evaluate their argument exactly once.
#ifndef FACETUNE_CORE_UTIL_STATUS_MACROS_H_
#define FACETUNE_CORE_UTIL_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define FACETUNE_STATUS_CONCAT_INNER_(a, b) a##b
#define FACETUNE_STATUS_CONCAT_(a, b) FACETUNE_STATUS_CONCAT_INNER_(a, b)

#define RETURN_IF_ERROR(expr)                            \
  do {                                                   \
    const ::absl::Status _facetune_status = (expr);      \
    if (!_facetune_status.ok()) return _facetune_status; \
  } while (0)

#define ASSIGN_OR_RETURN(lhs, expr) \
  FACETUNE_ASSIGN_OR_RETURN_IMPL_(  \
      FACETUNE_STATUS_CONCAT_(_facetune_statusor_, __LINE__), lhs, expr)

#define FACETUNE_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                                    \
  if (!statusor.ok()) return std::move(statusor).status();   \
  lhs = std::move(statusor).value()

#endif  // FACETUNE_CORE_UTIL_STATUS_MACROS_H_
