add_library(facetune_trainer_commands
  figures.cc
  synth_command.cc
  eval_baselines_command.cc)
target_include_directories(facetune_trainer_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_trainer_commands
  PUBLIC facetune_data facetune_eval facetune_deformation_transfer facetune_render
  PRIVATE nlohmann_json::nlohmann_json facetune_util facetune_warnings)

add_executable(facetune-train main.cc)
target_link_libraries(facetune-train PRIVATE facetune_trainer_commands
  facetune_mesh CLI11::CLI11 facetune_warnings)
install(TARGETS facetune-train RUNTIME DESTINATION bin)
