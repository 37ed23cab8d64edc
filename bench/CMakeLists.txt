add_executable(bench_esdf bench_esdf.cpp edt_search_model.cpp)
target_link_libraries(bench_esdf PRIVATE aerobatch::aerobatch nlohmann_json::nlohmann_json CLI11::CLI11)
add_executable(bench_render bench_render.cpp render_footprint.cpp render_warp_requests.cpp)
target_link_libraries(bench_render PRIVATE aerobatch::aerobatch nlohmann_json::nlohmann_json CLI11::CLI11)
# the edge checker's gather ceiling launches a kernel, so it compiles as CUDA where CUDA is on
set_source_files_properties(field_gather.cpp PROPERTIES LANGUAGE ${AEROBATCH_KERNEL_LANGUAGE})
add_executable(bench_plan bench_plan.cpp field_gather.cpp edge_footprint.cpp edge_warp_requests.cpp)
target_link_libraries(bench_plan PRIVATE aerobatch::aerobatch nlohmann_json::nlohmann_json CLI11::CLI11)
add_executable(bench_dynamics bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE aerobatch::aerobatch aerobatch_dynamics nlohmann_json::nlohmann_json CLI11::CLI11)
# OMPL's planners beside ours, where OMPL is installed (Debian's libompl-dev; .ci/run installs it)
find_package(ompl QUIET)
# libompl alone: OMPL_LIBRARIES also names Boost's development libraries, which libompl-dev does
# not pull in (libompl itself links their runtime)
find_library(AEROBATCH_OMPL_LIBRARY ompl HINTS ${OMPL_LIBRARY_DIRS})
if(OMPL_FOUND AND AEROBATCH_OMPL_LIBRARY)
  add_executable(bench_ompl bench_ompl.cpp)
  target_include_directories(bench_ompl SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(bench_ompl PRIVATE aerobatch::aerobatch ${AEROBATCH_OMPL_LIBRARY} nlohmann_json::nlohmann_json CLI11::CLI11)
endif()
if(AEROBATCH_BUILD_TESTS)
  # the search model on empty worlds, in closed form: 23 of 24 planes repeat the one below, 16 of
  # them (all but each block's first of 3) in their block, and the floors end every pass 3 search
  # at once
  add_test(NAME BenchEsdf.SearchModelOnEmptyWorlds COMMAND bench_esdf --family empty --cpu-count 1
    --reps 1 --model-worlds 2 --json ${CMAKE_CURRENT_BINARY_DIR}/bench_esdf_empty.json)
  # a form that does not exist is refused before anything runs, naming the flag (and, in a CUDA
  # build, the forms there are)
  add_test(NAME BenchEsdf.UnknownVariantIsRefused COMMAND bench_esdf --variants no_such_form)
  set_tests_properties(BenchEsdf.UnknownVariantIsRefused PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "bench_esdf: error: --variants: ")
  set_tests_properties(BenchEsdf.SearchModelOnEmptyWorlds PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "3 planes a block; planes copied in blocks 66.7 %, equal to the plane below 95.8 %.*pass 3 pairs [0-9.]+ \\(floored 0.00\\)")
endif()
if(TARGET bench_ompl AND AEROBATCH_BUILD_TESTS)
  # in the test suite: the peer plans and writes its JSON, and bad input is refused by name
  add_test(NAME BenchOmpl.PlansBesideOurs COMMAND bench_ompl --maps empty,window --seeds 0:3
    --iters 300 --json ${CMAKE_CURRENT_BINARY_DIR}/bench_ompl_smoke.json)
  set_tests_properties(BenchOmpl.PlansBesideOurs PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "window +informed +ours - ompl.*wrote .*bench_ompl_smoke.json")
  add_test(NAME BenchOmpl.RefusesEmptySeedRange COMMAND bench_ompl --seeds 5:5)
  set_tests_properties(BenchOmpl.RefusesEmptySeedRange PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "error: --seeds: got '5:5'; allowed: FIRST:END")
  add_test(NAME BenchOmpl.RefusesASignedSeed COMMAND bench_ompl --seeds 0:-1)
  set_tests_properties(BenchOmpl.RefusesASignedSeed PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "error: --seeds: got '0:-1'; allowed: FIRST:END")
  add_test(NAME BenchOmpl.RefusesAnUnwritableJsonPath COMMAND bench_ompl --maps empty --seeds 0:1
    --iters 10 --json ${CMAKE_CURRENT_BINARY_DIR}/no-such-directory/out.json)
  set_tests_properties(BenchOmpl.RefusesAnUnwritableJsonPath PROPERTIES LABELS cpu
    PASS_REGULAR_EXPRESSION "error: --json: got '.*no-such-directory/out.json'")
endif()
