# The sweeper, one folder per part of the design:
#   sweeps/      sweep descriptions, expansion into jobs, identity and reuse, shared settled
#                beds, result tables, band peaks, export and import;
#   scheduling/  running jobs: the job runner every backend shares, the local worker pool,
#                the Slurm backend (commands, spool, scheduler);
#   optimise/    optimisation descriptions and the NLopt search over jobs;
#   planning/    what a scene, sweep or optimisation will cost (accuracy planner, cost model).
# One library: the parts call each other (a sweep is scheduled, an optimisation queues sweeps).
file(GLOB_RECURSE SWEEPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SWEEPER_SOURCES)
  add_library(granudamp_sweeper STATIC ${SWEEPER_SOURCES})
  target_include_directories(granudamp_sweeper PUBLIC ${GRANUDAMP_SOURCE_DIR})
  target_link_libraries(granudamp_sweeper PUBLIC granudamp_scene_io granudamp_results)
  target_link_libraries(granudamp_sweeper PRIVATE NLopt::nlopt ZLIB::ZLIB)
endif()
