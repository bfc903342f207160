find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(envs_test envs_test.cpp classic_control_test.cpp memory_tasks_test.cpp)
target_link_libraries(envs_test PRIVATE exac::envs GTest::gtest_main exac_warnings)
gtest_discover_tests(envs_test DISCOVERY_TIMEOUT 60)

add_executable(core_test core_test.cpp config_test.cpp checkpoint_test.cpp trainer_test.cpp learner_test.cpp
  models_test.cpp gru_backend_test.cpp carried_memory_test.cpp tensorboard_io_test.cpp continuous_test.cpp)
target_link_libraries(core_test PRIVATE exac::core GTest::gtest_main exac_warnings)
if(EXAC_PCH)
  target_precompile_headers(core_test REUSE_FROM exac_core)
endif()
gtest_discover_tests(core_test DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "EXAC_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")

add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_tmp)
set_tests_properties(cli PROPERTIES TIMEOUT 600)
add_test(NAME bad_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad_input_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/bad_input_tmp)
set_tests_properties(bad_input PROPERTIES TIMEOUT 600)
# Every relative link and anchor of README.md and docs/ resolves.
add_test(NAME links COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/links_test.py ${CMAKE_SOURCE_DIR})
add_test(NAME cli_envs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_envs_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_envs_tmp)
set_tests_properties(cli_envs PROPERTIES TIMEOUT 600)

add_executable(stats_test stats_test.cpp)
target_link_libraries(stats_test PRIVATE exac::stats GTest::gtest_main exac_warnings)
gtest_discover_tests(stats_test DISCOVERY_TIMEOUT 60)

# TorchScript exports: C++ equality tests, then the same exports read by PyTorch.
add_executable(deploy_test deploy_test.cpp)
target_link_libraries(deploy_test PRIVATE exac::deploy GTest::gtest_main exac_warnings)
gtest_discover_tests(deploy_test DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "EXAC_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")
set(EXPORT_FIXTURES ${CMAKE_CURRENT_BINARY_DIR}/export_fixtures)
add_test(NAME export_fixtures COMMAND deploy_test
  --gtest_filter=*CarriesItsMetadataAndWritesFixtures*:*GivesTheMeanItsClippedActionAndTheLogStd*)
set_tests_properties(export_fixtures PROPERTIES FIXTURES_SETUP exports ENVIRONMENT
  "EXAC_EXPORT_FIXTURES=${EXPORT_FIXTURES};EXAC_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp_fixtures")
# exac stats against SciPy (python3-scipy): moments, tests, IQM, probability of improvement, permutations.
add_test(NAME stats_scipy COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/stats_scipy_test.py $<TARGET_FILE:exac>)
# The study summarizers' Welch interval from two arms' t intervals (tools/studies/study_stats.py) against SciPy.
add_test(NAME study_stats COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study_stats_test.py ${CMAKE_SOURCE_DIR})
add_test(NAME export_python COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/export_test.py
  ${EXPORT_FIXTURES} ${CMAKE_SOURCE_DIR} $<TARGET_FILE:exac>)
set_tests_properties(export_python PROPERTIES FIXTURES_REQUIRED exports TIMEOUT 300)

# The Python module (pytest, python3-pytest): its environments against exac rollout, Gymnasium's
# VectorEnv conventions, its agents against exac act and evaluate, bad input (tests/python; docs/python.md).
if(TARGET exac_python)
  add_test(NAME python COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python PROPERTIES TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;EXAC=$<TARGET_FILE:exac>;EXAC_SOURCE=${CMAKE_SOURCE_DIR}")
endif()

# tools/tune.py with the real Optuna on SQLite.
add_test(NAME tune COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tune_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/tune_tmp)
set_tests_properties(tune PROPERTIES TIMEOUT 600)
# TensorBoard event files decoded by protobuf (protoc + python3-protobuf), every scalar against the CSV files.
add_test(NAME tensorboard COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tensorboard_test.py $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/tensorboard_tmp)
set_tests_properties(tensorboard PROPERTIES TIMEOUT 300)
# exac compare and tools/tune.py on a real one-node Slurm with PostgreSQL (root; skipped otherwise).
add_test(NAME slurm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/slurm_tmp)
set_tests_properties(slurm PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)

add_executable(analysis_test analysis_test.cpp)
target_link_libraries(analysis_test PRIVATE exac::analysis GTest::gtest_main exac_warnings)
gtest_discover_tests(analysis_test DISCOVERY_TIMEOUT 60)

add_executable(explain_test explain_test.cpp)
target_link_libraries(explain_test PRIVATE exac::explain GTest::gtest_main exac_warnings)
target_compile_definitions(explain_test PRIVATE EXAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(explain_test DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "EXAC_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")

# Fixed-seed fingerprints of short runs and evaluations (tools/crc_table.py):
# a refactor that changes any result fails here.
add_test(NAME gym_reference COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/gym_reference.py --exac $<TARGET_FILE:exac>
  --episodes 10)
add_test(NAME crc_table COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/crc_table.py --exac $<TARGET_FILE:exac>)
set_tests_properties(crc_table PROPERTIES TIMEOUT 600)

# Nothing a user saved is lost (tests/data_loss_test.sh).
add_test(NAME data_loss COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/data_loss_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/data_loss_tmp)
set_tests_properties(data_loss PROPERTIES TIMEOUT 300)

# report.html in headless Chromium: console, images, overflow, links (tests/browser_test.sh).
add_test(NAME browser COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh $<TARGET_FILE:exac>
  ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/browser_tmp)
set_tests_properties(browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

# Fuzz corpora and every kept crasher, replayed through each libFuzzer harness
# with the ordinary compiler (tools/fuzz.sh does the fuzzing, with clang).
set(FUZZ_LIBS_config exac::io)
set(FUZZ_LIBS_checkpoint exac::io nlohmann_json::nlohmann_json)
set(FUZZ_LIBS_regimes exac::envs)
set(FUZZ_LIBS_rewards exac::io exac::stats fmt::fmt nlohmann_json::nlohmann_json)
set(FUZZ_LIBS_act_line exac::io fmt::fmt nlohmann_json::nlohmann_json)
set(FUZZ_LIBS_rollout_input exac::io fmt::fmt)
set(FUZZ_LIBS_export exac::deploy)
foreach(name config checkpoint regimes rewards act_line rollout_input export)
  set(extra)
  if(name STREQUAL "rewards")
    set(extra ${CMAKE_SOURCE_DIR}/tools/stats_output.cpp)
  elseif(name STREQUAL "act_line")
    set(extra ${CMAKE_SOURCE_DIR}/src/deploy/act_input.cpp)
  elseif(name STREQUAL "rollout_input")
    set(extra ${CMAKE_SOURCE_DIR}/tools/rollout_input.cpp)
  endif()
  add_executable(fuzz_replay_${name} fuzz/fuzz_${name}.cpp fuzz/replay_main.cpp ${extra})
  target_link_libraries(fuzz_replay_${name} PRIVATE ${FUZZ_LIBS_${name}} exac_warnings)
  target_include_directories(fuzz_replay_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name}
    ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/crashes/${name})
endforeach()
