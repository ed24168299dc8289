facetune_test(mesh_test SOURCES mesh_test.cc validate_test.cc LIBS facetune_mesh)
facetune_test(mesh_io_test SOURCES mesh_io_test.cc obj_rewrite_test.cc uv_seams_test.cc
  LIBS facetune_mesh)
facetune_test(gltf_rig_test SOURCES gltf_rig_test.cc LIBS facetune_gltf facetune_data
  nlohmann_json::nlohmann_json GTest::gmock)
facetune_test(draco_codec_test SOURCES draco_codec_test.cc draco_hostile_test.cc
  draco_positions_test.cc
  LIBS facetune_mesh draco::draco)

# The ICT ARKit rig as .glb, for the JavaScript glTF checks.
add_executable(write_ict_arkit_glb write_ict_arkit_glb.cc)
target_link_libraries(write_ict_arkit_glb PRIVATE facetune_gltf facetune_data
  facetune_util facetune_testing_data facetune_warnings)
