file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(granudamp ${APP_SOURCES})
target_link_libraries(granudamp PRIVATE granudamp_scene_io CLI11::CLI11)
