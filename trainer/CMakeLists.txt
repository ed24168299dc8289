add_library(facetune_trainer_commands
  baselines.cc
  figures.cc
  synth_command.cc
  eval_baselines_command.cc
  split_options.cc)
target_include_directories(facetune_trainer_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_trainer_commands
  PUBLIC facetune_data facetune_eval facetune_deformation_transfer facetune_render
  PRIVATE nlohmann_json::nlohmann_json facetune_util facetune_warnings)


# Training (libtorch).
add_library(facetune_training
  training.cc
  training_data.cc
  linear_bases.cc
  presets.cc
  run_files.cc)
target_include_directories(facetune_training PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_training
  PUBLIC facetune_nn facetune_data facetune_eval
  PRIVATE facetune_util absl::strings facetune_warnings)

add_library(facetune_train_command
  train_command.cc
  eval_command.cc
  eval_split.cc
  compact_command.cc
  eval_rig_command.cc
  eval_register_command.cc
  eval_stream_command.cc
  performance_frames.cc
  class_support_command.cc
  rig_tuning.cc
  tune_rig_command.cc
  model_bundle.cc)
target_include_directories(facetune_train_command PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_train_command
  PUBLIC facetune_training facetune_model facetune_retarget
    facetune_trainer_commands
  PRIVATE facetune_topology nlohmann_json::nlohmann_json facetune_util
          facetune_warnings)

add_executable(facetune-train main.cc cli_flags.cc)
target_link_libraries(facetune-train PRIVATE facetune_trainer_commands
  facetune_train_command facetune_mesh CLI11::CLI11 facetune_warnings)
install(TARGETS facetune-train RUNTIME DESTINATION bin)
