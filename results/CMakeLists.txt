# The SQLite results store. Knows nothing of the engine.
file(GLOB RESULTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(RESULTS_SOURCES)
  add_library(granudamp_results STATIC ${RESULTS_SOURCES})
  target_include_directories(granudamp_results PUBLIC ${GRANUDAMP_SOURCE_DIR})
  target_link_libraries(granudamp_results PUBLIC SQLite::SQLite3 Threads::Threads)
endif()
