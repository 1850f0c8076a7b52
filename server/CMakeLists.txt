# The HTTP API (docs/api.md): a thin layer over the sweeper and the store.
file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SERVER_SOURCES)
  add_library(granudamp_server STATIC ${SERVER_SOURCES})
  target_include_directories(granudamp_server PUBLIC ${GRANUDAMP_SOURCE_DIR})
  target_link_libraries(granudamp_server PUBLIC granudamp_sweeper
                        PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
endif()
