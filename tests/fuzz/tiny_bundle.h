// A tiny but real model bundle for the request fuzzer: a 12 x 12 grid
// surface (144 vertices, 242 triangles, 110 mm across, a smooth bump in z),
// a 2-level CoMA hierarchy (factor 4: 144 -> 36 -> 9) with spirals of
// length 9, an untrained small Generator (channels {8, 8}, hidden 16) built
// after torch::manual_seed(11), three expression classes with fixed style
// codes. Each call to the fuzzer then costs well under a millisecond of model
// time, and a positions-only mesh of the template is about 1 KB, so seeds
// stay small and mutations reach the model.
//
// Deterministic: the template, the faces and the class codes do not depend on
// libtorch (the seeds written from them are reproducible); the weights do.
#ifndef FACETUNE_TESTS_FUZZ_TINY_BUNDLE_H_
#define FACETUNE_TESTS_FUZZ_TINY_BUNDLE_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"

namespace facetune::fuzzing {

inline constexpr int kTinyGridSide = 12;
inline constexpr char kTinyModelName[] = "tiny";

// The template: vertex r * side + c at (10 c, 10 r, bump) mm.
Mesh TinyTemplate();
// Four distinct faces of the template's topology: the template itself and
// three smooth deformations of a few mm.
std::vector<Positions> TinyFaces();
// The bundle `name` `version`; `residual` sets architecture.residual (the
// default preset's translation).
absl::StatusOr<BundleContents> TinyBundle(int64_t version, bool residual);

}  // namespace facetune::fuzzing

#endif  // FACETUNE_TESTS_FUZZ_TINY_BUNDLE_H_
