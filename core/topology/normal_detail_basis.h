// A basis of smooth displacements along a mesh's vertex normals: Gaussian
// radial functions of the distance to centres spread over the mesh (a
// farthest-point sample of its vertices), each moving every vertex along its
// normal. Registration fits it beside the identity modes, so that a face's
// smooth detail beyond the identity model (a fuller cheek, a bump on the
// nose) is taken as detail along the surface's normal instead of being
// forced into identity coefficients that also slide the face along its
// surface (docs/registration.md, "Choices").
#ifndef FACETUNE_CORE_TOPOLOGY_NORMAL_DETAIL_BASIS_H_
#define FACETUNE_CORE_TOPOLOGY_NORMAL_DETAIL_BASIS_H_

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// [3 V, functions] float64: column j holds, at rows 3v..3v+2, the unit
// normal of vertex v times exp(-|x_v - c_j|^2 / (2 sd^2)), c_j the j-th
// farthest-point centre (the first: vertex 0), distances in the mesh's
// units. InvalidArgument for a mesh without triangles, functions outside
// [1, V] or sd <= 0.
absl::StatusOr<Eigen::MatrixXd> NormalDetailBasis(const Mesh& mesh,
                                                  int functions, double sd);

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_NORMAL_DETAIL_BASIS_H_
