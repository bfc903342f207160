if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  # Precompiled headers need these sloppiness settings to be cacheable.
  set(CMAKE_CXX_COMPILER_LAUNCHER
      ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CCACHE_PROGRAM})
endif()

# models/ compiles for the build machine's processor (docs/gru_kernels.md,
# "Native code"); -DEXAC_NATIVE=OFF builds a binary for any x86-64 processor.
option(EXAC_NATIVE "Compile models/ for the build machine's processor (-march=native)" ON)
set(EXAC_NATIVE_FLAGS "")
if(EXAC_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native EXAC_HAVE_MARCH_NATIVE)
  if(EXAC_HAVE_MARCH_NATIVE)
    set(EXAC_NATIVE_FLAGS -march=native)
  else()
    message(STATUS "EXAC_NATIVE: the compiler does not take -march=native; models/ stays portable")
  endif()
endif()
