add_library(exac_warnings INTERFACE)
target_compile_options(exac_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
