# End-to-end: the real `facetune` binary converting real files.
add_test(NAME client.convert_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/convert_e2e_test.sh $<TARGET_FILE:facetune>)
