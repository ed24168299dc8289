// Internal to core/model: rebuilding a bundle's network (topology and
// generator weights) and the libtorch-exception border. Not a public API.
#ifndef FACETUNE_CORE_MODEL_GENERATOR_LOADING_H_
#define FACETUNE_CORE_MODEL_GENERATOR_LOADING_H_

#include <c10/util/Exception.h>

#include <exception>
#include <memory>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "core/model/bundle.h"
#include "core/nn/facetune_gan.h"

namespace facetune::internal {

// Runs `f` with exceptions (libtorch's c10::Error and any std::exception)
// turned into a status of `code`: the border between libtorch and facetune's
// absl::Status code. Inference inputs are checked first, so an exception
// there is an internal error; at load time it means bad bundle contents.
template <typename F>
auto Guarded(absl::StatusCode code, const char* what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const c10::Error& e) {
    return absl::Status(
        code, absl::StrCat(what, ": libtorch: ", e.what_without_backtrace()));
  } catch (const std::exception& e) {
    return absl::Status(code, absl::StrCat(what, ": ", e.what()));
  }
}

// The network topology of the bundle's hierarchy and spirals, checked against
// its template and architecture; InvalidArgument (or the deserializer's
// code) naming what differs.
absl::StatusOr<std::shared_ptr<const NetTopology>> LoadTopology(
    const BundleContents& bundle);

// Builds the Generator of the bundle's architecture and loads its weights
// (eval mode); InvalidArgument naming the first tensor whose shape differs.
absl::StatusOr<Generator> LoadGenerator(
    const BundleContents& bundle, std::shared_ptr<const NetTopology> topology);

}  // namespace facetune::internal

#endif  // FACETUNE_CORE_MODEL_GENERATOR_LOADING_H_
