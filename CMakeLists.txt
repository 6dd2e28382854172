cmake_minimum_required(VERSION 3.25)
project(crnfrac VERSION 0.1.0 DESCRIPTION "Dynamic fracture of 2D continuous random networks" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# -march=native suits cluster builds made on the nodes that run them; turn it off for portable
# binaries. -fno-math-errno lets GCC vectorise sqrt in the force kernels.
option(CRNFRAC_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
add_compile_options(-Wall -Wextra -fno-math-errno)
if(CRNFRAC_NATIVE)
  add_compile_options(-march=native)
endif()
# The force kernel gathers neighbour positions. On AMD Zen (this project's development machines)
# scalar loads beat the vector gather instructions: the CRN kernel runs 1.23x faster without them
# (docs/fracture.md, Speed). Intel cores gather well: configure with -DCRNFRAC_VECTOR_GATHERS=ON.
option(CRNFRAC_VECTOR_GATHERS "Let GCC use vector gather instructions" OFF)
if(NOT CRNFRAC_VECTOR_GATHERS AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-mtune-ctrl=^use_gather_2parts,^use_gather_4parts,^use_gather)
endif()

# AddressSanitizer + UndefinedBehaviorSanitizer for the test suite's sanitizer build
# (tools/test --sanitize); -O1 -g (after Release's -O3) compiles faster and reports lines.
option(CRNFRAC_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(CRNFRAC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -O1 -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-openmpi)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)
# SuiteSparse's CHOLMOD (Debian libsuitesparse-dev ships no CMake or pkg-config file for it).
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

# What a speed figure needs beside it: the compiler and the flags this build compiled with.
get_directory_property(CRNFRAC_COMPILE_OPTIONS COMPILE_OPTIONS)
string(TOUPPER "${CMAKE_BUILD_TYPE}" CRNFRAC_BUILD_TYPE_UPPER)
list(JOIN CRNFRAC_COMPILE_OPTIONS " " CRNFRAC_COMPILE_OPTIONS_TEXT)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${CRNFRAC_BUILD_TYPE_UPPER}} ${CRNFRAC_COMPILE_OPTIONS_TEXT}" CRNFRAC_CXX_FLAGS)
set(CRNFRAC_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
configure_file(include/crnfrac/version.hpp.in ${PROJECT_BINARY_DIR}/include/crnfrac/version.hpp @ONLY)

# The physics library: every module except the command-line front end.
file(GLOB CRNFRAC_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM CRNFRAC_SOURCES ${PROJECT_SOURCE_DIR}/src/main.cpp)
add_library(crnfrac_core STATIC ${CRNFRAC_SOURCES})
target_include_directories(crnfrac_core PUBLIC include ${PROJECT_BINARY_DIR}/include ${METIS_INCLUDE_DIR}
                           ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(crnfrac_core PUBLIC MPI::MPI_CXX PkgConfig::HDF5 PkgConfig::PETSC ${METIS_LIBRARY} ${CHOLMOD_LIBRARY}
                      fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

# The executable: a thin main dispatching to one file per subcommand.
file(GLOB CRNFRAC_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(crnfrac src/main.cpp ${CRNFRAC_CLI_SOURCES})
target_include_directories(crnfrac PRIVATE src)
target_link_libraries(crnfrac PRIVATE crnfrac_core CLI11::CLI11)
install(TARGETS crnfrac)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
