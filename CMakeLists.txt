cmake_minimum_required(VERSION 3.25)
project(granudamp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRANUDAMP_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(GRANUDAMP_WERROR "Treat warnings as errors" ON)
# The libraries and the libFuzzer targets of fuzz/ only, instrumented (clang; bench/fuzz.sh).
option(GRANUDAMP_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(GRANUDAMP_WERROR)
  add_compile_options(-Werror)
endif()
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3)
endif()
if(GRANUDAMP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12 reports its own AVX-512 intrinsics (the `__Y = __Y` idiom of avxintrin.h,
  # inlined from Eigen's reductions) as maybe uninitialised when optimising with
  # -fsanitize (like https://gcc.gnu.org/bugzilla/show_bug.cgi?id=105616), which -Werror
  # turns into a failed build; the Release build keeps the warning.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()
if(GRANUDAMP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GRANUDAMP_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # -Wno-unknown-warning-option: the pragmas that quiet GCC's false positives name GCC's
  # warning groups. -O1 without -g: libFuzzer's advice, and quicker to build.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -Wno-unknown-warning-option -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

set(GRANUDAMP_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
add_subdirectory(jsonschema)
add_subdirectory(engine)
add_subdirectory(results)
add_subdirectory(sweeper)
add_subdirectory(server)
if(GRANUDAMP_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()
add_subdirectory(app)
# A unity build of the binary and its libraries (scripts/quickstart.sh turns it on for a
# newcomer's first build): their sources compiled in batches of 8, so that nlohmann-json's
# and Eigen's templates are parsed and instantiated once a batch, not once a file. A cold
# build of the binary took 184 CPU-seconds instead of 417 (README.md, how long the first
# command takes); a changed source recompiles its batch, so a developer's build keeps it
# off. The tests are not batched either way.
option(GRANUDAMP_UNITY_BUILD "Compile the granudamp binary and its libraries as unity batches" OFF)
if(GRANUDAMP_UNITY_BUILD)
  set_target_properties(granudamp_jsonschema granudamp_engine granudamp_scene_io
                        granudamp_results granudamp_sweeper granudamp_server granudamp
                        PROPERTIES UNITY_BUILD ON)
endif()
add_subdirectory(bench)

enable_testing()
add_subdirectory(tests)
