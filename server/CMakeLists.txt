# The HTTP API (docs/api.md): a thin layer over the sweeper and the store.
file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The dashboard's files (docs/dashboard.md), compiled in: the binary serves them alone.
file(GLOB_RECURSE DASHBOARD_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/*)
set(DASHBOARD_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/dashboard_files.cpp)
add_custom_command(
  OUTPUT ${DASHBOARD_SOURCE}
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/dashboard -DOUTPUT=${DASHBOARD_SOURCE}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_files.cmake
  DEPENDS ${DASHBOARD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_files.cmake
  COMMENT "Embedding the dashboard's files")
if(SERVER_SOURCES)
  add_library(granudamp_server STATIC ${SERVER_SOURCES} ${DASHBOARD_SOURCE})
  target_include_directories(granudamp_server PUBLIC ${GRANUDAMP_SOURCE_DIR})
  target_link_libraries(granudamp_server PUBLIC granudamp_sweeper
                        PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
endif()
# TLS for serve --tls-cert/--tls-key (server/guarded_server.cpp speaks it on its own stream).
find_package(OpenSSL REQUIRED)
target_link_libraries(granudamp_server PRIVATE OpenSSL::SSL)
