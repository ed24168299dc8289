# core/topology: spirals (SpiralNet++), the CoMA mesh hierarchy with its
# sampling operators, the uniform Laplacian, and their serialization. See the
# headers in this directory; OpenMesh stays inside the .cc files.
add_library(facetune_topology
  closest_point.cc
  decimate.cc
  hierarchy.cc
  laplacian.cc
  nonrigid_icp.cc
  normal_detail_basis.cc
  openmesh_internal.cc
  serialize.cc
  similarity.cc
  sparse_op.cc
  spiral.cc)
target_include_directories(facetune_topology PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_topology
  PUBLIC facetune_mesh Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
  PRIVATE OpenMeshCore OpenMeshTools ZLIB::ZLIB facetune_warnings)
# OpenMesh's VectorT<double> is left uninitialised by its default
# constructor, which GCC 12 reports from inside OpenMesh's property arrays.
set_source_files_properties(decimate.cc hierarchy.cc openmesh_internal.cc
  PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
