# Sweeps: descriptions, expansion into jobs, identity and reuse, the worker pool.
file(GLOB SWEEPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SWEEPER_SOURCES)
  add_library(granudamp_sweeper STATIC ${SWEEPER_SOURCES})
  target_include_directories(granudamp_sweeper PUBLIC ${GRANUDAMP_SOURCE_DIR})
  target_link_libraries(granudamp_sweeper PUBLIC granudamp_scene_io granudamp_results)
  target_link_libraries(granudamp_sweeper PRIVATE NLopt::nlopt ZLIB::ZLIB)
endif()
