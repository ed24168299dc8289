# core/: the library every binary links. No gRPC or Prometheus here.

add_library(facetune_util
  util/file.cc)
target_include_directories(facetune_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_util
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE facetune_warnings)

add_library(facetune_mesh
  mesh/mesh.cc
  mesh/validate.cc
  mesh/draco_header.cc
  mesh/draco_codec.cc
  mesh/openmesh_io.cc
  mesh/text_precheck.cc
  mesh/mesh_io.cc)
target_include_directories(facetune_mesh PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_mesh
  PUBLIC facetune_util Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE draco::draco OpenMeshCore ZLIB::ZLIB facetune_warnings)
