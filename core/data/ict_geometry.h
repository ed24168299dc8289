// Per-vertex geometry shared by the ict-coupled laws (core/data/ict_synth.h,
// core/data/ict_law_b.h): 1-rings, area-weighted normals, neighbour
// smoothing. Internal to core/data.
#ifndef FACETUNE_CORE_DATA_ICT_GEOMETRY_H_
#define FACETUNE_CORE_DATA_ICT_GEOMETRY_H_

#include <Eigen/Core>
#include <vector>

#include "core/mesh/mesh.h"

namespace facetune::ict {

// Each vertex's neighbours along the mesh's edges, in increasing order.
std::vector<std::vector<int>> VertexNeighbours(const Mesh& m);

// Area-weighted vertex normals, [V] unit vectors (+z where undefined).
std::vector<Eigen::Vector3d> VertexNormals(const Positions& p,
                                           const Triangles& t);

// Neighbour averaging of unit vectors, renormalised after each round.
void SmoothNormals(const std::vector<std::vector<int>>& nb, int iterations,
                   std::vector<Eigen::Vector3d>* n);

// Neighbour averaging of a scalar field: each round replaces every value by
// the mean of itself and its neighbours.
void SmoothScalars(const std::vector<std::vector<int>>& nb, int iterations,
                   std::vector<double>* f);

// The rotation taking unit `from` onto unit `to`, its angle multiplied by
// gain and capped at max_angle (radians).
Eigen::Matrix3d RotateOnto(const Eigen::Vector3d& from,
                           const Eigen::Vector3d& to, double gain,
                           double max_angle);

// A third of the area of the triangles around each vertex, [V].
std::vector<double> VertexAreas(const Positions& p, const Triangles& t);

}  // namespace facetune::ict

#endif  // FACETUNE_CORE_DATA_ICT_GEOMETRY_H_
