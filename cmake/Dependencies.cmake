# Every dependency is a Debian 12 package (see tools/setup.sh).
find_package(Torch REQUIRED)          # libtorch-dev
find_package(fmt REQUIRED)            # libfmt-dev
find_package(nlohmann_json REQUIRED)  # nlohmann-json3-dev
find_package(CLI11 REQUIRED)          # libcli11-dev
find_package(tomlplusplus REQUIRED)   # libtomlplusplus-dev
find_package(Eigen3 REQUIRED NO_MODULE)  # libeigen3-dev
find_package(Boost REQUIRED)          # libboost-math-dev (header-only)
find_package(Threads REQUIRED)
