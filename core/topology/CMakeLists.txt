# core/topology: spirals (SpiralNet++), the CoMA mesh hierarchy with its
# sampling operators, the uniform Laplacian, and their serialization. See the
# headers in this directory; OpenMesh stays inside the .cc files.
add_library(facetune_topology
  closest_point.cc
  hierarchy.cc
  laplacian.cc
  openmesh_internal.cc
  serialize.cc
  sparse_op.cc
  spiral.cc)
target_include_directories(facetune_topology PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_topology
  PUBLIC facetune_mesh Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
  PRIVATE OpenMeshCore ZLIB::ZLIB facetune_warnings)
