# -DEXAC_SANITIZE=ON: AddressSanitizer and UndefinedBehaviorSanitizer on
# every exac target (LibTorch itself is not instrumented). Run by
# tools/sanitize.sh in its own build folder; suppressions, each with its
# reason, are in tests/sanitizers/.
option(EXAC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(EXAC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
