add_test(NAME trainer.synth_eval_baselines_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/trainer_e2e_test.sh $<TARGET_FILE:facetune-train>)

facetune_test(training_test SOURCES training_test.cc
  LIBS facetune_training facetune_train_command facetune_model facetune_data)
