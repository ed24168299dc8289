add_library(facetune_mesh
  mesh.cc
  validate.cc
  draco_header.cc
  draco_codec.cc
  draco_positions.cc
  obj_reader.cc
  openmesh_io.cc
  text_precheck.cc
  mesh_io.cc)
target_include_directories(facetune_mesh PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_mesh
  PUBLIC facetune_util Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE draco::draco OpenMeshCore ZLIB::ZLIB facetune_warnings)
