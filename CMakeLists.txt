cmake_minimum_required(VERSION 3.25)
project(granular VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# The microcode fix for Intel's JCC erratum (Skylake to Cascade Lake) makes a jump that crosses or
# ends on a 32-byte boundary slow, and where the hot loops' jumps fall moves with unrelated edits: on
# a CPU of that class a FIRE step at 10^4 spheres ran 8-10 % slower after a change that left its
# contact kernel untouched, and 2-7 % with the jumps padded.
# Alignment only (nop padding): the same results.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-Wa,-mbranches-within-32B-boundaries" GRANULAR_HAS_JCC_PADDING)
if(GRANULAR_HAS_JCC_PADDING)
  add_compile_options(-Wa,-mbranches-within-32B-boundaries)
endif()

# Falling off the end of a non-void function is undefined behaviour that GCC at -O3 turns into
# a jump into whatever code follows: two benchmarks' run() ended that way and destroyed their
# workspace twice ("double free or corruption" after the last table row).
add_compile_options(-Werror=return-type)

option(GRANULAR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(GRANULAR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json REQUIRED)
# CHOLMOD (SuiteSparse) for the supernodal sparse Cholesky solver; Debian ships no CMake config.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
# UMFPACK (same package) for the non-symmetric Newton matrix of sliding frictional contacts.
find_library(UMFPACK_LIBRARY umfpack REQUIRED)
add_library(cholmod INTERFACE)
target_include_directories(cholmod INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(cholmod INTERFACE ${UMFPACK_LIBRARY} ${CHOLMOD_LIBRARY})

# Version string stamped into every output file (tool, version, git describe).
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE GRANULAR_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT GRANULAR_GIT_DESCRIBE)
  set(GRANULAR_GIT_DESCRIBE "unknown")
endif()

# Developers working on one part can leave others out of their build tree, e.g.
# -DGRANULAR_SKIP="transport;deform" (each part lives in its own folders and tests).
set(GRANULAR_SKIP "" CACHE STRING "parts to leave out of this build (mechanics, deform, transport, tools)")

enable_testing()
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(tools/core)
set(_tool_part_compact mechanics)
set(_tool_part_deform deform)
set(_tool_part_conduct transport)
set(_tool_part_rdf transport)
foreach(tool pack shuffle compact deform conduct rdf)
  set(_skip OFF)
  if(DEFINED _tool_part_${tool} AND _tool_part_${tool} IN_LIST GRANULAR_SKIP)
    set(_skip ON)
  endif()
  if(EXISTS ${CMAKE_SOURCE_DIR}/tools/${tool}/CMakeLists.txt AND NOT _skip)
    add_subdirectory(tools/${tool})
  endif()
endforeach()
add_subdirectory(tests)
if(EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
