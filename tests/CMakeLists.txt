find_package(GTest REQUIRED)
include(GoogleTest)

# tests/support: independent references that share no code with what they check
add_library(aerobatch_test_support STATIC support/brute_force_edt.cpp
  support/analytic_scenes.cpp support/dense_edge_check.cpp)
target_link_libraries(aerobatch_test_support PUBLIC aerobatch::aerobatch)
target_include_directories(aerobatch_test_support PUBLIC ${PROJECT_SOURCE_DIR})

# One file, one executable. Tests are host code: they drive the library through its backends, so
# they compile with the host compiler even in CUDA builds (kernel code lives in the library).
function(aerobatch_add_test name label)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE aerobatch_test_support GTest::gtest_main ${ARGN})
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

# A test that runs the built aerobatch program (tests/support/cli_fixture.h).
function(aerobatch_add_cli_test name)
  aerobatch_add_test(${name} cpu nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE AEROBATCH_CLI_PATH="$<TARGET_FILE:aerobatch_cli>")
  add_dependencies(${name} aerobatch_cli)
endfunction()

aerobatch_add_test(test_rng cpu)
aerobatch_add_test(test_npy cpu)
aerobatch_add_test(test_edt cpu)
aerobatch_add_test(test_edt_analytic cpu)
aerobatch_add_test(test_field cpu)
aerobatch_add_test(test_worlds cpu nlohmann_json::nlohmann_json)
aerobatch_add_cli_test(test_cli)
aerobatch_add_test(test_gpu_equivalence gpu)
aerobatch_add_test(test_render_trace cpu)
aerobatch_add_test(test_render cpu)
aerobatch_add_test(test_render_noise cpu)
aerobatch_add_test(test_render_png cpu)
aerobatch_add_cli_test(test_render_cli)
aerobatch_add_test(test_plan_math cpu)
aerobatch_add_test(test_plan_maps cpu)
aerobatch_add_test(test_plan_edges cpu)
aerobatch_add_test(test_plan cpu)
aerobatch_add_cli_test(test_plan_cli)
aerobatch_add_cli_test(test_sweep_cli)
# sweeps under mpirun (CPU backend): registered only where MPI was found
if(AEROBATCH_WITH_MPI)
  aerobatch_add_cli_test(test_sweep_mpi)
  target_compile_definitions(test_sweep_mpi PRIVATE AEROBATCH_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  # worlds, render and track under mpirun: the single process's bytes
  aerobatch_add_cli_test(test_batch_mpi)
  target_compile_definitions(test_batch_mpi PRIVATE AEROBATCH_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
aerobatch_add_test(test_plan_events cpu)
aerobatch_add_test(test_plan_knearest cpu)
aerobatch_add_cli_test(test_plan_events_cli)
aerobatch_add_test(test_dynamics cpu aerobatch_dynamics)
aerobatch_add_test(test_dynamics_control cpu aerobatch_dynamics)
aerobatch_add_test(test_dynamics_traj cpu aerobatch_dynamics)
aerobatch_add_test(test_dynamics_batch_traj cpu aerobatch_dynamics)
aerobatch_add_cli_test(test_dynamics_cli)
