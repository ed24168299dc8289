add_library(facetune_mesh
  mesh.cc
  validate.cc
  draco_header.cc
  draco_codec.cc
  draco_positions.cc
  obj_reader.cc
  obj_rewrite.cc
  obj_uvs.cc
  uv_seams.cc
  openmesh_io.cc
  text_precheck.cc
  mesh_io.cc)
target_include_directories(facetune_mesh PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_mesh
  PUBLIC facetune_util Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE draco::draco OpenMeshCore ZLIB::ZLIB facetune_warnings)

# Blendshape rigs as binary glTF (gltf_rig.h), through tinygltf.
add_library(facetune_gltf gltf_meshopt.cc gltf_rig.cc gltf_rig_decode.cc)
target_include_directories(facetune_gltf PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_gltf
  PUBLIC facetune_mesh absl::status absl::statusor
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json facetune_util
    meshoptimizer::meshoptimizer facetune_warnings)
