file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE granudamp_scene_io)
endforeach()
# api_bench drives a real server with cpp-httplib's client; its read-path mode expands a
# sweep over examples/scenes/quick.json and runs the granudamp binary's export.
if(TARGET api_bench)
  target_link_libraries(api_bench PRIVATE granudamp_server granudamp_sweeper PkgConfig::HTTPLIB
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(api_bench PRIVATE GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}"
                             GRANUDAMP_BINARY="$<TARGET_FILE:granudamp>")
  add_dependencies(api_bench granudamp)
endif()
# The checkpoint bench keeps its checkpoint in a real store.
if(TARGET checkpoint_bench)
  target_link_libraries(checkpoint_bench PRIVATE granudamp_results)
endif()
# The cost model bench reads examples/scenes/quick.json by default.
if(TARGET cost_model_bench)
  target_compile_definitions(cost_model_bench PRIVATE
                             GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}")
endif()
# The expansion bench sweeps over examples/scenes/quick.json with the sweeper.
if(TARGET expansion_bench)
  target_link_libraries(expansion_bench PRIVATE granudamp_sweeper)
  target_compile_definitions(expansion_bench PRIVATE
                             GRANUDAMP_SOURCE_DIR="${GRANUDAMP_SOURCE_DIR}")
endif()
# The roofline bench's multiply-adds are compiled for the engine's target (x86-64-v4 or
# v3), so its peak is the one the engine's kernel could reach.
if(TARGET roofline_bench)
  get_target_property(GRANUDAMP_ENGINE_OPTIONS granudamp_engine COMPILE_OPTIONS)
  if(GRANUDAMP_ENGINE_OPTIONS)
    target_compile_options(roofline_bench PRIVATE ${GRANUDAMP_ENGINE_OPTIONS})
  endif()
endif()
