# The DEM core: Eigen and OpenMP only.
file(GLOB ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(granudamp_engine STATIC ${ENGINE_SOURCES})
target_include_directories(granudamp_engine PUBLIC ${GRANUDAMP_SOURCE_DIR})
target_link_libraries(granudamp_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
target_compile_options(granudamp_engine PRIVATE -march=x86-64-v3)

# Scene files and results as JSON/CSV/VTK: the engine's input/output, kept apart so the
# core never sees nlohmann-json.
file(GLOB IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
add_library(granudamp_scene_io STATIC ${IO_SOURCES})
target_link_libraries(granudamp_scene_io PUBLIC granudamp_engine granudamp_jsonschema)
target_compile_definitions(granudamp_scene_io PUBLIC
  GRANUDAMP_SCHEMA_DIR="${GRANUDAMP_SOURCE_DIR}/schemas")
