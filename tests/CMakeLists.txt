include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(granudamp_tests ${TEST_SOURCES})
target_link_libraries(granudamp_tests PRIVATE granudamp_scene_io GTest::gtest_main)
target_compile_definitions(granudamp_tests PRIVATE
  GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}"
  GRANUDAMP_BINARY="$<TARGET_FILE:granudamp>"
  JSON_SCHEMA_TEST_SUITE_DIR="/usr/share/json-schema-test-suite")
add_dependencies(granudamp_tests granudamp)
# The per-test limit catches a hang, not slowness: under -fsanitize=address,undefined the
# engine runs about ten times slower (HardCases.LinkHundredTimesHeavierAndLighterThanTheGranules,
# 24-68 s in a Release build, passed 600 s there), so that build allows five times more.
if(GRANUDAMP_SANITIZE)
  set(GRANUDAMP_TEST_TIMEOUT_S 3000)
else()
  set(GRANUDAMP_TEST_TIMEOUT_S 600)
endif()
gtest_discover_tests(granudamp_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${GRANUDAMP_TEST_TIMEOUT_S})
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
# 300 s, or the sanitizer build's limit: its server runs each DEM job ten times slower.
if(GRANUDAMP_SANITIZE)
  set_tests_properties(DashboardBrowser PROPERTIES TIMEOUT ${GRANUDAMP_TEST_TIMEOUT_S})
else()
  set_tests_properties(DashboardBrowser PROPERTIES TIMEOUT 300)
endif()

# The Slurm backend against a real single-node cluster (tests/slurm/). ctest brings the
# cluster up before these tests (scripts/slurm-up.sh: as root; otherwise it records why
# not and the tests skip saying so) and stops it after them; one test at a time on it.
set(SLURM_TEST_CLUSTER ${CMAKE_BINARY_DIR}/slurm-cluster)
add_executable(granudamp_slurm_tests slurm/slurm_backend_test.cpp)
target_include_directories(granudamp_slurm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(granudamp_slurm_tests PRIVATE granudamp_sweeper GTest::gtest_main
                      nlohmann_json::nlohmann_json SQLite::SQLite3 PkgConfig::HTTPLIB)
target_compile_definitions(granudamp_slurm_tests PRIVATE
  GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}"
  GRANUDAMP_BINARY="$<TARGET_FILE:granudamp>")
add_dependencies(granudamp_slurm_tests granudamp)
add_test(NAME slurm_cluster_up
         COMMAND ${GRANUDAMP_SOURCE_DIR}/scripts/slurm-up.sh ${SLURM_TEST_CLUSTER})
add_test(NAME slurm_cluster_down
         COMMAND ${GRANUDAMP_SOURCE_DIR}/scripts/slurm-down.sh ${SLURM_TEST_CLUSTER})
set_tests_properties(slurm_cluster_up PROPERTIES FIXTURES_SETUP slurm_cluster)
set_tests_properties(slurm_cluster_down PROPERTIES FIXTURES_CLEANUP slurm_cluster)
gtest_discover_tests(granudamp_slurm_tests DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED slurm_cluster RESOURCE_LOCK slurm_cluster
             ENVIRONMENT "GRANUDAMP_SLURM_DIR=${SLURM_TEST_CLUSTER}")

# The image (docker/Dockerfile) built with buildah and run with podman (docs/containers.md);
# exit 77 (skipped) where that cannot run: not root, no buildah, no mount namespaces, or
# not asked for (GRANUDAMP_CONTAINER_TEST=1, set by scripts/test.sh --containers).
add_test(NAME ContainerImage COMMAND ${GRANUDAMP_SOURCE_DIR}/scripts/container-test.sh $<TARGET_FILE:granudamp>)
set_tests_properties(ContainerImage PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3600)

# The redraw of docs/paper.md from exports (scripts/paper_figures.py): its fits against
# closed forms, and a real sweep exported and drawn.
add_test(NAME PaperFigures
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_figures_test.py $<TARGET_FILE:granudamp>)
set_tests_properties(PaperFigures PROPERTIES TIMEOUT 300)
# The paper study's driver (scripts/paper_study.sh): a real sweep killed with SIGKILL keeps
# its finished job in the export, and a run on no store resumes from it; SIGTERM or SIGINT
# to the script alone stops the sweep and puts its running job back in the queue.
add_test(NAME PaperStudyResume
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/paper_study_test.py $<TARGET_FILE:granudamp>)
set_tests_properties(PaperStudyResume PROPERTIES TIMEOUT 600)
# The accuracy study's tables and plots (scripts/accuracy_study.py) on the committed exports:
# paired errors and the scatter against the exports' own records, the page block, the axes.
add_test(NAME AccuracyStudyTables
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/accuracy_study_test.py)
set_tests_properties(AccuracyStudyTables PROPERTIES TIMEOUT 300)
# The error bar's coverage check (scripts/error_bar_coverage.py) on its committed export:
# the stored error bars against their terms, and the docs' table against the data.
add_test(NAME ErrorBarCoverage
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/error_bar_coverage_test.py)

# The quick bed's design-curve validation (scripts/design_curve_study.py) on its committed
# export: the 0.3 s map within 0.3 dB of all 26 coupled runs, and docs/design-curves.md's
# tables against the data.
add_test(NAME DesignCurveStudy
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/design_curve_study_test.py $<TARGET_FILE:granudamp>)
set_tests_properties(DesignCurveStudy PROPERTIES TIMEOUT 300)

# Shorter runs' answers read from a long run's series (scripts/duration_from_series.py),
# against real shorter runs in the accuracy study's export.
add_test(NAME DurationFromSeries
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/duration_from_series_test.py)
set_tests_properties(DurationFromSeries PROPERTIES TIMEOUT 300)

# scripts/install-deps.sh's list against the packages of what the build and the tests use
# (tests/install_deps_test.py): CMake's found files, the binaries' libraries, the programs
# the tests run and require; with clang, after FuzzBuild, its build's files too.
set(INSTALL_DEPS_TEST_ARGS ${GRANUDAMP_SOURCE_DIR} ${CMAKE_BINARY_DIR} $<TARGET_FILE:granudamp>
    $<TARGET_FILE:granudamp_tests> $<TARGET_FILE:granudamp_slurm_tests>)
# The libFuzzer targets (fuzz/, docs/reliability.md "Fuzzing"), where clang is installed:
# built once by clang (FuzzBuild), then each run from its seeds for a few seconds, 1 s in
# the normal suite and 5 s in the sanitizer build. bench/fuzz.sh runs them for longer.
find_program(GRANUDAMP_CLANGXX clang++)
if(GRANUDAMP_CLANGXX)
  if(GRANUDAMP_SANITIZE)
    set(FUZZ_SECONDS 5)
  else()
    set(FUZZ_SECONDS 1)
  endif()
  set(FUZZ_DIR ${GRANUDAMP_SOURCE_DIR}/build-fuzz)
  add_test(NAME FuzzBuild COMMAND ${GRANUDAMP_SOURCE_DIR}/bench/fuzz.sh --build-only ${FUZZ_DIR})
  set_tests_properties(FuzzBuild PROPERTIES FIXTURES_SETUP fuzz_targets TIMEOUT 3600)
  foreach(target scene_reader sweep_reader optimisation_reader packing_reader override_parser
                 http_request)
    add_test(NAME Fuzz.${target}
             COMMAND ${GRANUDAMP_SOURCE_DIR}/bench/fuzz.sh --no-build ${target} ${FUZZ_SECONDS}
                     ${FUZZ_DIR})
    set_tests_properties(Fuzz.${target} PROPERTIES FIXTURES_REQUIRED fuzz_targets TIMEOUT 300)
  endforeach()
endif()
if(GRANUDAMP_CLANGXX)
  list(APPEND INSTALL_DEPS_TEST_ARGS --cache ${FUZZ_DIR})
endif()
add_test(NAME InstallDepsList COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/install_deps_test.py
                                      ${INSTALL_DEPS_TEST_ARGS})
set_tests_properties(InstallDepsList PROPERTIES TIMEOUT 120)
if(GRANUDAMP_CLANGXX)
  set_tests_properties(InstallDepsList PROPERTIES FIXTURES_REQUIRED fuzz_targets)
endif()
