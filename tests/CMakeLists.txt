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
# The dashboard in a real browser (tests/browser/, docs/dashboard.md): node, npm and
# chromium come from scripts/install-deps.sh, playwright-core from the committed lock file.
add_test(NAME DashboardBrowser
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh $<TARGET_FILE:granudamp>
                 ${CMAKE_BINARY_DIR}/dashboard-screenshots)
set_tests_properties(DashboardBrowser PROPERTIES TIMEOUT 300)
