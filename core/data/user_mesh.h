// Results on a user's own mesh: a change computed on the registered template
// (core/data/face_registration.h) carried to every vertex of the user's mesh
// of any topology, in the user's frame.
//
// Each user vertex takes the displacement of its closest point on the
// registered template (the triangle's corners' displacements by its
// barycentric weights), rotated and scaled into the user's frame, times a
// falloff of its distance d to the template: 1 for d <= full_within_mm, 0 for
// d >= zero_beyond_mm, a raised cosine between, so that a neck or the back
// of a head moves smoothly to still. Separate parts (connected components
// other than the largest: eyeballs, teeth) stay still by default, or move
// rigidly by their vertices' mean displacement; CarriedMesh reports them.
// Attributes other than positions (UVs, normals' topology, materials) are
// the caller's and pass through unchanged: only positions change.
#ifndef FACETUNE_CORE_DATA_USER_MESH_H_
#define FACETUNE_CORE_DATA_USER_MESH_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/data/face_registration.h"
#include "core/mesh/mesh.h"

namespace facetune {

enum class SeparateParts { kStill, kRigid };

struct CarryOptions {
  double full_within_mm = 2.0;   // template mm
  double zero_beyond_mm = 30.0;  // > full_within_mm
  SeparateParts separate_parts = SeparateParts::kStill;
};

struct CarriedMesh {
  Positions positions;         // [user vertices, 3], the user's frame
  int64_t separate_parts = 0;  // components other than the largest
  int64_t separate_vertices = 0;
};

// The user's length unit per template millimetre, from the registration's
// scale: the nearest of mm (1), cm (0.1), inch (1 / 25.4) and m (0.001)
// when the scale is within a factor 1.4 of it (faces differ in size by less),
// else the scale itself. Dividing user positions by it gives millimetres.
double UserUnitsPerMm(const Similarity& to_user);

// A correspondence that came from elsewhere (the wire): a similarity with
// a finite scale > 0 and a proper rotation, and per user vertex a triangle
// in [0, template_faces), finite barycentric weights summing to 1 and a
// finite distance. InvalidArgument naming the first vertex that is not.
absl::Status CheckCorrespondence(const Registration& registration,
                                 int64_t template_faces);

// `before` and `after` are template faces ([6706, 3] mm, template frame;
// `before` normally the registration's face). InvalidArgument for sizes that
// do not match the registration or the template, a correspondence
// CheckCorrespondence refuses, or a bad falloff.
absl::StatusOr<CarriedMesh> CarryToUserMesh(const Mesh& user,
                                            const Registration& registration,
                                            const Triangles& template_triangles,
                                            const Positions& before,
                                            const Positions& after,
                                            const CarryOptions& options = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_USER_MESH_H_
