# The DEM core: Eigen and OpenMP only.
file(GLOB ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/contact/*.cpp)
add_library(granudamp_engine STATIC ${ENGINE_SOURCES})
target_include_directories(granudamp_engine PUBLIC ${GRANUDAMP_SOURCE_DIR})
target_link_libraries(granudamp_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
# The batched pair kernel (pair_batch.hpp) is one loop of roots, divisions and selects;
# the compiler vectorises it only when a root need not set errno and a division in a
# select need not be kept from trapping. Neither changes a computed value.
target_compile_options(granudamp_engine PRIVATE -fno-math-errno -fno-trapping-math)
# AVX2 + FMA where the build machine has them (the contact loop is ~15 % faster); the
# CPU is checked, not just the compiler, so a build never emits instructions it can't run.
option(GRANUDAMP_X86_64_V4 "Compile the engine for x86-64-v4 (AVX-512) if the CPU has it" ON)
option(GRANUDAMP_X86_64_V3 "Compile the engine for x86-64-v3 (AVX2, FMA) if the CPU has it" ON)
if(GRANUDAMP_X86_64_V3 AND EXISTS /proc/cpuinfo)
  file(READ /proc/cpuinfo GRANUDAMP_CPUINFO)
  if(GRANUDAMP_CPUINFO MATCHES " avx2 " AND GRANUDAMP_CPUINFO MATCHES " fma " AND
     GRANUDAMP_CPUINFO MATCHES " bmi2 ")
    if(GRANUDAMP_X86_64_V4 AND GRANUDAMP_CPUINFO MATCHES " avx512f " AND
       GRANUDAMP_CPUINFO MATCHES " avx512bw " AND GRANUDAMP_CPUINFO MATCHES " avx512dq " AND
       GRANUDAMP_CPUINFO MATCHES " avx512vl ")
      target_compile_options(granudamp_engine PRIVATE -march=x86-64-v4)
    else()
      target_compile_options(granudamp_engine PRIVATE -march=x86-64-v3)
    endif()
  endif()
endif()

# Scene files and results as JSON/CSV/VTK: the engine's input/output, kept apart so the
# core never sees nlohmann-json.
file(GLOB IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
add_library(granudamp_scene_io STATIC ${IO_SOURCES})
target_link_libraries(granudamp_scene_io PUBLIC granudamp_engine granudamp_jsonschema)
target_compile_definitions(granudamp_scene_io PUBLIC
  GRANUDAMP_SCHEMA_DIR="${GRANUDAMP_SOURCE_DIR}/schemas")
