// Checks a Mesh before it is used: geometry sanity and topology identity.
//
// Every function returns OkStatus or InvalidArgument with a message that names
// the first offending vertex or face, so a user can find it in their file.
#ifndef FACETUNE_CORE_MESH_VALIDATE_H_
#define FACETUNE_CORE_MESH_VALIDATE_H_

#include "absl/status/status.h"
#include "core/mesh/mesh.h"

namespace facetune {

struct ValidateOptions {
  // Reject meshes with no vertices or no faces.
  bool require_faces = true;
  // Reject faces that repeat a vertex index (a,a,b). Zero-area faces with
  // distinct indices are geometry, not topology, and are allowed.
  bool reject_degenerate_faces = true;
  // Reject NaN and Inf coordinates. Off only where the consumer checks every
  // coordinate itself (FaceModel checks each face it is given).
  bool require_finite = true;
};

// Finite coordinates (no NaN or Inf; see require_finite), every index in [0,
// V), and, by default, no face repeating a vertex.
absl::Status ValidateMesh(const Mesh& mesh,
                          const ValidateOptions& options = {});

// Same topology as `reference`: equal vertex count and an identical face array
// (same faces, same order, same corner order). The message names the first
// difference, e.g. "face 12 is (4, 5, 9), expected (4, 9, 5)".
absl::Status CheckSameTopology(const Mesh& mesh, const Mesh& reference);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_VALIDATE_H_
