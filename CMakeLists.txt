cmake_minimum_required(VERSION 3.25)
project(exac VERSION 0.1.0 LANGUAGES CXX)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Defaults)      # build type, C++17, ccache
include(Warnings)      # exac_warnings INTERFACE target
include(Sanitizers)    # -DEXAC_SANITIZE=ON: ASan + UBSan
include(Dependencies)  # LibTorch, Eigen, CLI11, fmt, nlohmann_json, toml++, Boost.Math

option(EXAC_BUILD_TESTS "Build the GoogleTest suites and CLI tests" ON)
option(EXAC_BUILD_BENCHMARKS "Build the Google Benchmark programs under tests/bench" OFF)
# Measured on 2 cores without ccache (6 LibTorch translation units): clean build
# 145 s with the precompiled header against 130 s without, a one-file rebuild
# 27.3 s against 26.6 s. It does not pay yet; re-measure as models/ grows.
option(EXAC_PCH "Precompile the LibTorch headers" OFF)

# The Python module (below) links exac's static libraries into a shared object: they are compiled
# position-independent, without semantic interposition, so that calls between them stay direct.
option(EXAC_PYTHON "Build the Python module (src/python)" ON)
if(EXAC_PYTHON AND NOT EXAC_SANITIZE)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options(-fno-semantic-interposition)
endif()

# envs/: plain C++, no LibTorch.
add_library(exac_envs STATIC envs/env.cpp envs/cartpole.cpp envs/acrobot.cpp envs/mountain_car.cpp
  envs/continuous_control.cpp
  envs/registry.cpp envs/vector_env.cpp envs/card_games.cpp envs/position_only_cartpole.cpp envs/previous_action.cpp)
# Gymnasium computes in plain float64: no fused multiply-adds, so that
# trajectories match it step for step (docs/environments.md).
target_compile_options(exac_envs PRIVATE -ffp-contract=off)
add_library(exac::envs ALIAS exac_envs)
target_include_directories(exac_envs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_envs PRIVATE exac_warnings)

# models/model_spec.cpp: the typed model description, no LibTorch (the config reads it too).
add_library(exac_model_spec STATIC models/model_spec.cpp)
target_include_directories(exac_model_spec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_model_spec PRIVATE exac_warnings)

# models/: the reference torch::nn modules; models/executors/: their fast executors.
add_library(exac_models STATIC models/baseline.cpp models/baseline_script.cpp models/recurrent.cpp
  models/recurrent_script.cpp models/factory.cpp
  models/executors/fused_model.cpp models/executors/head_inference.cpp models/executors/head_training.cpp
  models/executors/kernels.cpp models/executors/fused_gru.cpp models/executors/packed_gru.cpp
  models/executors/packed_gru_avx512.cpp models/executors/packed_gru_avx2.cpp models/executors/packed_gru_sse2.cpp)
add_library(exac::models ALIAS exac_models)
target_include_directories(exac_models PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_models PUBLIC ${TORCH_LIBRARIES} exac_model_spec PRIVATE Eigen3::Eigen fmt::fmt exac_warnings)
# The fused kernels' Eigen code for this machine's vector width, and only
# here: GCC 12.2 vectorising exac's other code for AVX2/AVX-512 dropped a
# double -> float rounding (envs/acrobot.cpp's reset). Eigen objects compiled
# for two vector widths agree on heap alignment through the one
# EIGEN_MAX_ALIGN_BYTES of cmake/Dependencies.cmake. docs/gru_kernels.md.
if(EXAC_NATIVE_FLAGS)
  target_compile_options(exac_models PRIVATE ${EXAC_NATIVE_FLAGS} -ffp-contract=off)
  target_compile_definitions(exac_models PRIVATE EXAC_NATIVE_KERNELS=1)
endif()
# The inference GRU's kernels (models/executors/packed_gru_kernels.hpp), once per
# instruction set, chosen at run time (models/executors/packed_gru.cpp) in native and
# portable builds alike; each file's flags come after the target's
# (-march=native, -ffp-contract=off), so they win. They multiply and add in
# one rounding where the instruction set can: fused multiply-adds made the
# B = 16 encoder 21% faster on AVX-512 (docs/gru_kernels.md, "The inference GRU").
set_source_files_properties(models/executors/packed_gru_avx512.cpp PROPERTIES COMPILE_OPTIONS
  "-mavx512f;-mavx2;-mfma;-ffp-contract=fast")
set_source_files_properties(models/executors/packed_gru_avx2.cpp PROPERTIES COMPILE_OPTIONS
  "-mno-avx512f;-mavx2;-mfma;-ffp-contract=fast")
set_source_files_properties(models/executors/packed_gru_sse2.cpp PROPERTIES COMPILE_OPTIONS "-mno-avx;-mno-fma")
# oneDNN's fused GRU (models/executors/fused_gru.cpp, docs/gru_kernels.md): the default
# GRU backend where libdnnl-dev is installed, LibTorch's GRU otherwise.
if(EXAC_HAVE_ONEDNN)
  target_link_libraries(exac_models PRIVATE DNNL::dnnl)
  target_compile_definitions(exac_models PRIVATE EXAC_HAVE_ONEDNN=1)
endif()

# src/io config and files: no LibTorch (toml++ stays private here, so that its
# macros do not reach the targets that share exac_core's precompiled header).
add_library(exac_io STATIC src/io/config.cpp src/io/config_checks.cpp src/io/files.cpp src/io/tensorboard.cpp src/io/figures.cpp src/io/figure_scripts.cpp
  src/io/csv.cpp src/io/suggest.cpp src/io/toml_text.cpp src/io/printable.cpp src/io/table.cpp)
add_library(exac::io ALIAS exac_io)
if(EXAC_HAVE_ONEDNN)
  target_compile_definitions(exac_io PRIVATE EXAC_HAVE_ONEDNN=1)  # model.gru_backend's default
endif()
target_include_directories(exac_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_io PUBLIC exac::envs exac_model_spec PRIVATE tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json fmt::fmt
  exac_warnings)

# src/stats: descriptive statistics and tests (Boost.Math), no LibTorch.
add_library(exac_stats STATIC src/stats/stats.cpp src/stats/aggregate.cpp)
add_library(exac::stats ALIAS exac_stats)
target_include_directories(exac_stats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_stats PUBLIC Boost::headers PRIVATE exac_warnings)

# src/explain analyses: PCA, t-SNE, k-means (Eigen), no LibTorch.
add_library(exac_analysis STATIC src/explain/analysis.cpp src/explain/tsne.cpp src/explain/tsne_affinities.cpp
  src/explain/probes.cpp)
# t-SNE's repulsion sums have clones for AVX-512 and AVX2 (src/explain/tsne.cpp): none may fuse a
# multiply and an add, so that every processor gets the same embedding.
set_source_files_properties(src/explain/tsne.cpp src/explain/tsne_affinities.cpp PROPERTIES COMPILE_OPTIONS
  -ffp-contract=off)
add_library(exac::analysis ALIAS exac_analysis)
target_include_directories(exac_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_analysis PUBLIC Eigen3::Eigen exac::envs PRIVATE Threads::Threads exac_warnings)

# src/: training, evaluation, checkpoints.
add_library(exac_core STATIC
  src/rl/window.cpp src/rl/rollout.cpp src/rl/returns.cpp src/rl/losses.cpp src/rl/amp.cpp
  src/rl/data_parallel.cpp src/rl/learner.cpp src/rl/play.cpp src/rl/evaluation.cpp src/rl/mode_switcher.cpp
  src/rl/checkpoint.cpp src/rl/training_state.cpp src/rl/trainer.cpp src/rl/run_directory.cpp src/rl/open_run.cpp
  src/rl/tensorboard_sink.cpp)
add_library(exac::core ALIAS exac_core)
target_include_directories(exac_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_core
  PUBLIC exac::io exac::envs exac::models nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE exac::stats exac_warnings)
if(EXAC_PCH)
  target_precompile_headers(exac_core PRIVATE <torch/torch.h> <nlohmann/json.hpp>)
endif()

# src/deploy: TorchScript export, exac act, evaluate --model.
add_library(exac_deploy STATIC src/deploy/torchscript.cpp src/deploy/deploy.cpp src/deploy/act_input.cpp src/deploy/agent.cpp
  src/deploy/export_check.cpp)
add_library(exac::deploy ALIAS exac_deploy)
target_include_directories(exac_deploy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_deploy PUBLIC exac::core PRIVATE exac_warnings)

# src/explain: recording, saliency and the report (LibTorch in the recorder only).
add_library(exac_explain STATIC src/explain/recorder.cpp src/explain/sanity.cpp src/explain/report.cpp src/explain/report_parts.cpp
  src/explain/report_page.cpp src/explain/section_saliency.cpp src/explain/section_attention.cpp
  src/explain/section_pca.cpp src/explain/section_hidden.cpp src/explain/section_clusters.cpp
  src/explain/section_learning.cpp src/explain/section_checks.cpp)
add_library(exac::explain ALIAS exac_explain)
target_include_directories(exac_explain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exac_explain PUBLIC exac::core exac::analysis PRIVATE exac_warnings)

# tools/: the exac program (no LibTorch headers: it compiles fast).
add_executable(exac tools/main.cpp tools/cli_common.cpp tools/cmd_train.cpp
  tools/cmd_evaluate.cpp tools/cmd_rollout.cpp tools/rollout_input.cpp tools/cmd_envs.cpp tools/cmd_stats.cpp
  tools/cmd_compare.cpp tools/compare_jobs.cpp tools/compare_slurm.cpp tools/compare_report.cpp tools/compare_outputs.cpp tools/stats_output.cpp tools/cmd_deploy.cpp tools/cmd_explain.cpp)
target_link_libraries(exac PRIVATE exac::deploy exac::explain exac::core exac::stats CLI11::CLI11 fmt::fmt exac_warnings)
install(TARGETS exac RUNTIME DESTINATION bin)

# The Python module `exac` (pybind11 from Debian's pybind11-dev; docs/python.md): the package in
# build/python/exac (tools/setup.sh puts build/python on Python's path), or installed by
# `cmake --install build` into EXAC_PYTHON_INSTALL_DIR under the prefix. Not in a sanitizer build:
# an ASan module cannot load into an uninstrumented interpreter.
if(EXAC_PYTHON AND NOT EXAC_SANITIZE)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  # Two extensions: _exac (the environments, plain C++) and _torch (agents and training, LibTorch),
  # so that `import exac` does not load LibTorch until exac.load or exac.train needs it.
  pybind11_add_module(exac_python MODULE src/python/module.cpp)
  set_target_properties(exac_python PROPERTIES OUTPUT_NAME _exac
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/exac)
  target_link_libraries(exac_python PRIVATE exac::envs exac_warnings)
  pybind11_add_module(exac_python_torch MODULE src/python/agents.cpp src/python/train.cpp
    src/python/external_env.cpp)
  set_target_properties(exac_python_torch PROPERTIES OUTPUT_NAME _torch
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/exac)
  target_link_libraries(exac_python_torch PRIVATE exac::deploy exac::explain exac_warnings)
  set(exac_python_files __init__.py spaces.py agent.py train.py external.py explain.py __main__.py)
  foreach(f ${exac_python_files})
    configure_file(src/python/exac/${f} ${CMAKE_BINARY_DIR}/python/exac/${f} COPYONLY)
  endforeach()
  set(EXAC_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where cmake --install puts the exac package, under the prefix")
  install(TARGETS exac_python exac_python_torch LIBRARY DESTINATION ${EXAC_PYTHON_INSTALL_DIR}/exac)
  list(TRANSFORM exac_python_files PREPEND src/python/exac/)
  install(FILES ${exac_python_files} DESTINATION ${EXAC_PYTHON_INSTALL_DIR}/exac)
endif()

if(EXAC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(EXAC_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
