// Heads of other topologies with exact ground truth, for the registration
// benchmark (trainer's eval-register, docs/registration.md "Evaluation"):
// a face of the template's topology rebuilt as a user would hold it.
//
//   1. remeshed: midpoint subdivision (new vertices on the original
//      triangles) then half-edge-collapse decimation to a vertex count
//      (core/topology/decimate.h), so every vertex lies on the original
//      surface at known barycentric weights of template vertices;
//   2. cropped: the top of the forehead (template y above its highest
//      vertex minus crop_mm) cut away;
//   3. given parts beyond the face: a shell for the back of the head and two
//      eyeball spheres, separate components;
//   4. vertices shuffled, triangles shuffled, and moved by a random
//      similarity (a rotation of up to 0.6 rad, the given scale: 0.001 for
//      a head in metres).
// Any face of the template's topology (the same person with an expression)
// is then known exactly on the head's face vertices (OnUserHead).
#ifndef FACETUNE_CORE_DATA_USER_HEAD_BENCHMARK_H_
#define FACETUNE_CORE_DATA_USER_HEAD_BENCHMARK_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/topology/similarity.h"

namespace facetune {

struct UserHeadOptions {
  int subdivisions = 0;         // midpoint subdivisions before decimating
  int64_t target_vertices = 0;  // of the face part after decimation; 0: none
  double crop_mm = 12.0;        // forehead band removed (template mm)
  bool back_of_head = true;
  bool eyeballs = true;
  double scale = 0.001;  // user units per template mm
  uint64_t seed = 1;
};

struct UserHead {
  Mesh mesh;           // the user's mesh, the user's frame
  Similarity to_user;  // the true template -> user similarity
  // Per user vertex: template vertex weights of its position on the face
  // (summing to 1), or empty for the added parts.
  std::vector<std::vector<std::pair<int32_t, float>>> on_template;
  // Per template vertex: true where the crop removed its surface (plus a
  // 2 mm margin): not scored.
  std::vector<bool> cropped;
  int64_t face_vertices = 0;
};

// `face`: a face of `triangles` (the template's), mm. InvalidArgument for a
// face without triangles or a target above what subdivision gives.
absl::StatusOr<UserHead> MakeUserHead(const Positions& face,
                                      const Triangles& triangles,
                                      const std::vector<int>& landmarks,
                                      const UserHeadOptions& options);

// `template_face` ([6706, 3] mm, the template's topology) on the head: each
// face vertex at its weights, in the user's frame; the added parts as the
// head has them.
Positions OnUserHead(const UserHead& head, const Positions& template_face);

// Smooth random detail beyond any identity model: `bumps` Gaussian bumps
// (sd 10 to 25 mm, centred on random vertices, random signs) along the
// vertex normals, scaled so the largest displacement is amplitude_mm.
// [V, 3] mm, to add to the face.
Positions SmoothDetail(const Mesh& face, double amplitude_mm, int bumps,
                       uint64_t seed);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_USER_HEAD_BENCHMARK_H_
