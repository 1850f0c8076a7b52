# libFuzzer targets (docs/reliability.md "Fuzzing"), built by clang with AddressSanitizer
# and UndefinedBehaviorSanitizer in their own build tree: bench/fuzz.sh configures it with
# -DGRANUDAMP_FUZZ=ON and runs them.
set(FUZZ_TARGETS scene_reader sweep_reader optimisation_reader packing_reader override_parser
                 http_request)
foreach(name ${FUZZ_TARGETS})
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name}_fuzz PRIVATE GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}")
endforeach()
foreach(name scene_reader override_parser packing_reader)
  target_link_libraries(${name}_fuzz PRIVATE granudamp_scene_io)
endforeach()
foreach(name sweep_reader optimisation_reader)
  target_link_libraries(${name}_fuzz PRIVATE granudamp_sweeper)
endforeach()
target_link_libraries(http_request_fuzz PRIVATE granudamp_server)
