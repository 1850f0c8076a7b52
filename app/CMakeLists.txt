file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(granudamp ${APP_SOURCES})
target_link_libraries(granudamp PRIVATE granudamp_scene_io CLI11::CLI11)
foreach(optional granudamp_server granudamp_sweeper granudamp_results)
  if(TARGET ${optional})
    target_link_libraries(granudamp PRIVATE ${optional})
  endif()
endforeach()
# sweep --server talks to granudamp serve (api_client.cpp). Never merged with other files by
# a unity build (CMAKE_UNITY_BUILD): httplib.h's <resolv.h> defines _res, a parameter
# name in the Eigen templates that design_curve_commands.cpp's headers bring in.
set_source_files_properties(api_client.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(granudamp PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
