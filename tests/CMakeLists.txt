find_package(GTest REQUIRED)
include(GoogleTest)

# Where a test lives: the tests of core/LAYER/x.h in tests/core/LAYER/, of server/ in
# tests/server/, of client/ in tests/client/; the end-to-end tests of the programs (shell) in tests/ itself and its folders.
add_executable(astroconv_unit_tests
  core/base/base_test.cc
  core/plane/collision_test.cc
  core/plane/focal_plane_test.cc
  core/plane/geometry_test.cc
  core/plane/robot_test.cc
  core/sim/image_test.cc
  core/sim/scene_test.cc
  core/sim/job_test.cc
  core/sim/simulator_test.cc
  core/sim/target_sampler_test.cc
  core/data/dataset_test.cc
  core/model/model_test.cc
  core/model/mlp_test.cc
  core/model/pooled_rows_test.cc
  core/learn/evaluation_test.cc
  core/learn/learning_test.cc
  core/learn/mlp_test.cc
  core/learn/pooled_teacher_test.cc
  core/eval/evaluator_test.cc
  core/plan/assignment_file_test.cc
  core/plan/field_test.cc
  core/plan/planner_test.cc
  core/proof/planner_bench_test.cc
)
target_link_libraries(astroconv_unit_tests PRIVATE astroconv::core GTest::gtest_main ${HDF5_C_LIBRARIES} svm ZLIB::ZLIB astroconv_warnings)
target_include_directories(astroconv_unit_tests SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(astroconv_unit_tests PRIVATE ASTROCONV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(astroconv_unit_tests DISCOVERY_TIMEOUT 60)

# The programs as a user runs them: flags, outputs, files, errors, interruption.
add_test(NAME cli_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE_DIR:astroconv> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_test PROPERTIES TIMEOUT 600)

if(ASTROCONV_BUILD_SERVING)
  # The server and clients: in-process and over loopback (reliability table, reloads, TLS).
  add_executable(astroconv_server_tests server/server_test.cc server/validation_test.cc
                 client/prediction_map_test.cc)
  target_link_libraries(astroconv_server_tests PRIVATE astroconv_server astroconv_client astroconv::core GTest::gtest_main astroconv_warnings)
  target_compile_definitions(astroconv_server_tests PRIVATE ASTROCONV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(astroconv_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
if(ASTROCONV_BUILD_SERVING)
  add_test(NAME serving_cli_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/serving_cli_test.sh $<TARGET_FILE_DIR:astroconv> ${PROJECT_SOURCE_DIR})
  set_tests_properties(serving_cli_test PROPERTIES TIMEOUT 600)
  # The Python client package: installed into a fresh venv, its pytest suite, the README example.
  add_test(NAME python_client_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.sh $<TARGET_FILE_DIR:astroconv> ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_client_test PROPERTIES TIMEOUT 600)
endif()

if(ASTROCONV_BUILD_SERVING)
  # The Kubernetes manifests against the Dockerfile, the .proto and the server's flags.
  add_test(NAME deploy_manifests_test
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy_manifests_test.py ${PROJECT_SOURCE_DIR} $<TARGET_FILE_DIR:astroconv>)
endif()

if(ASTROCONV_BUILD_SERVING AND ASTROCONV_BUILD_BENCHMARKS)
  # scripts/machine-bench.sh, issue 15's per-machine table: one repetition on a small bundle.
  add_test(NAME machine_bench_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/machine_bench_test.sh $<TARGET_FILE_DIR:astroconv> ${PROJECT_SOURCE_DIR})
  set_tests_properties(machine_bench_test PROPERTIES TIMEOUT 600)
endif()

# The core's layers: every include names a layer its target links (core/CMakeLists.txt).
add_test(NAME layering_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py ${PROJECT_SOURCE_DIR})
