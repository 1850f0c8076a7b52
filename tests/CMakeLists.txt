include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(granudamp_tests ${TEST_SOURCES})
target_link_libraries(granudamp_tests PRIVATE granudamp_scene_io GTest::gtest_main)
target_compile_definitions(granudamp_tests PRIVATE
  GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}"
  GRANUDAMP_BINARY="$<TARGET_FILE:granudamp>"
  JSON_SCHEMA_TEST_SUITE_DIR="/usr/share/json-schema-test-suite")
add_dependencies(granudamp_tests granudamp)
gtest_discover_tests(granudamp_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
foreach(optional granudamp_server granudamp_sweeper granudamp_results)
  if(TARGET ${optional})
    target_link_libraries(granudamp_tests PRIVATE ${optional})
  endif()
endforeach()
# The API tests talk to a real server with cpp-httplib's client.
target_link_libraries(granudamp_tests PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
# The image (docker/Dockerfile) built with buildah and run with podman (docs/containers.md);
# exit 77 (skipped) where that cannot run: not root, no buildah, no mount namespaces.
add_test(NAME ContainerImage COMMAND ${GRANUDAMP_SOURCE_DIR}/scripts/container-test.sh)
set_tests_properties(ContainerImage PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3600)
