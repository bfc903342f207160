find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(envs_test envs_test.cpp)
target_link_libraries(envs_test PRIVATE exac::envs GTest::gtest_main exac_warnings)
gtest_discover_tests(envs_test DISCOVERY_TIMEOUT 60)

add_executable(core_test core_test.cpp config_test.cpp checkpoint_test.cpp trainer_test.cpp
  models_test.cpp)
target_link_libraries(core_test PRIVATE exac::core GTest::gtest_main exac_warnings)
if(EXAC_PCH)
  target_precompile_headers(core_test REUSE_FROM exac_core)
endif()
gtest_discover_tests(core_test DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "EXAC_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")

add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_tmp)
set_tests_properties(cli PROPERTIES TIMEOUT 600)

add_executable(stats_test stats_test.cpp)
target_link_libraries(stats_test PRIVATE exac::stats GTest::gtest_main exac_warnings)
gtest_discover_tests(stats_test DISCOVERY_TIMEOUT 60)
