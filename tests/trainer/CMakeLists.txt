add_test(NAME trainer.synth_eval_baselines_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/trainer_e2e_test.sh $<TARGET_FILE:facetune-train>)

facetune_test(training_test SOURCES training_test.cc
  LIBS facetune_training facetune_train_command facetune_model facetune_data)
facetune_test(run_files_test SOURCES run_files_test.cc
  LIBS facetune_training facetune_util)
facetune_test(eval_split_test SOURCES eval_split_test.cc
  LIBS facetune_train_command facetune_data)

# SIGKILL at seeded points, then --resume: the same curve, no torn files.
add_test(NAME trainer.crash_resume
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/trainer_crash_test.sh $<TARGET_FILE:facetune-train>)
set_tests_properties(trainer.crash_resume PROPERTIES TIMEOUT 300)

# synth's benchmark variants: --law, --noise-mm, --sigma, --seed.
add_test(NAME trainer.synth_variants
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/synth_variants_test.sh $<TARGET_FILE:facetune-train>)

# A 500-step quick-objective bundle beats offset copy on the test split
# (~4 min).
add_test(NAME trainer.quality_beats_offset_copy
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/quality_check_test.sh $<TARGET_FILE:facetune-train>)
set_tests_properties(trainer.quality_beats_offset_copy PROPERTIES TIMEOUT 900)

# facetune-train compact (float16 weights) and the server serving the result.
add_test(NAME trainer.compact
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/compact_test.sh $<TARGET_FILE:facetune-train>
      $<TARGET_FILE:write_test_bundle> $<TARGET_FILE:facetune>
      $<TARGET_FILE:facetune-server>)
set_tests_properties(trainer.compact PROPERTIES TIMEOUT 120)

# The ICT shape set (synth --expressions ict), a smoke bundle on it and
# eval-rig's per-shape and combination scores.
add_test(NAME trainer.eval_rig
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/eval_rig_test.sh $<TARGET_FILE:facetune-train>)
set_tests_properties(trainer.eval_rig PROPERTIES TIMEOUT 600)
