# A client in another language: Python with Debian's python3-grpcio, code
# generated from proto/ at build time into this build directory (nothing
# generated is committed), calling GetModel and Transfer on the real
# facetune-server binary.
set(_py_gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
set(_py_proto "${PROJECT_SOURCE_DIR}/proto/facetune/v1/facetune.proto")
set(_py_outputs
  "${_py_gen_dir}/facetune/v1/facetune_pb2.py"
  "${_py_gen_dir}/facetune/v1/facetune_pb2_grpc.py")

# Debian's interpreter, where python3-grpcio and python3-grpc-tools live.
find_program(FACETUNE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(FACETUNE_PYTHON3)
  execute_process(COMMAND ${FACETUNE_PYTHON3} -c "import grpc, grpc_tools.protoc"
    RESULT_VARIABLE _py_grpc_rc OUTPUT_QUIET ERROR_QUIET)
endif()

if(FACETUNE_PYTHON3 AND _py_grpc_rc EQUAL 0)
  add_custom_command(
    OUTPUT ${_py_outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_py_gen_dir}"
    COMMAND ${FACETUNE_PYTHON3} -m grpc_tools.protoc
      --proto_path=${PROJECT_SOURCE_DIR}/proto
      --python_out=${_py_gen_dir}
      --grpc_python_out=${_py_gen_dir}
      facetune/v1/facetune.proto
    DEPENDS ${_py_proto}
    COMMENT "grpc_tools.protoc (Python): facetune/v1/facetune.proto"
    VERBATIM)
  # ALL: generated with the rest of the build (it takes a second).
  add_custom_target(facetune_python_proto ALL DEPENDS ${_py_outputs})

  add_test(NAME python.client_transfer
    COMMAND ${FACETUNE_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/client_test.py
      --gen-dir ${_py_gen_dir}
      --server $<TARGET_FILE:facetune-server>
      --write-bundle $<TARGET_FILE:write_test_bundle>)
  set_tests_properties(python.client_transfer PROPERTIES TIMEOUT 180)
else()
  message(WARNING "python3-grpcio / python3-grpc-tools missing "
    "(scripts/install-deps.sh installs them): the Python client test is "
    "registered but disabled")
  add_test(NAME python.client_transfer COMMAND false)
  set_tests_properties(python.client_transfer PROPERTIES DISABLED TRUE)
endif()
