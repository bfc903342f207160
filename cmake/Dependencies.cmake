# Every dependency is a Debian 12 package (see tools/setup.sh).
find_package(Torch REQUIRED)          # libtorch-dev
find_package(fmt REQUIRED)            # libfmt-dev
find_package(nlohmann_json REQUIRED)  # nlohmann-json3-dev
find_package(CLI11 REQUIRED)          # libcli11-dev
find_package(tomlplusplus REQUIRED)   # libtomlplusplus-dev
find_package(Eigen3 REQUIRED NO_MODULE)  # libeigen3-dev
# One Eigen alignment for every translation unit, the widest any of them vectorises for (AVX-512's
# 64 bytes): Eigen's inline allocator must be the same in all of them (one unit's allocation meets
# another's deallocation), and models/' native units pack their products into blocks that they store
# with aligned AVX-512 or AVX2 instructions (docs/gru_kernels.md, "One heap alignment").
add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=64)
find_package(Boost REQUIRED)          # libboost-math-dev (header-only)
find_package(Threads REQUIRED)
# libdnnl-dev (oneDNN 2.6, what Debian's LibTorch is built with): the fused
# GRU kernels. Optional: without it model.gru_backend is torch.
option(EXAC_ONEDNN "Use oneDNN's fused GRU kernels where libdnnl-dev is installed" ON)
set(EXAC_HAVE_ONEDNN OFF)
if(EXAC_ONEDNN)
  find_package(dnnl CONFIG QUIET)
  if(dnnl_FOUND)
    set(EXAC_HAVE_ONEDNN ON)
  else()
    message(WARNING "oneDNN (libdnnl-dev) not found: model.gru_backend defaults to torch, the slower reference")
  endif()
endif()
