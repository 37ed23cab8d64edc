find_package(GTest REQUIRED)
include(GoogleTest)

# tests/support: independent references that share no code with what they check
add_library(aerobatch_test_support STATIC support/brute_force_edt.cpp)
target_link_libraries(aerobatch_test_support PUBLIC aerobatch::aerobatch)
target_include_directories(aerobatch_test_support PUBLIC ${PROJECT_SOURCE_DIR})

# One file, one executable. Tests are host code: they drive the library through its backends, so
# they compile with the host compiler even in CUDA builds (kernel code lives in the library).
function(aerobatch_add_test name label)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE aerobatch_test_support GTest::gtest_main ${ARGN})
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

aerobatch_add_test(test_rng cpu)
aerobatch_add_test(test_npy cpu)
aerobatch_add_test(test_edt cpu)
aerobatch_add_test(test_edt_analytic cpu)
aerobatch_add_test(test_field cpu)
aerobatch_add_test(test_worlds cpu nlohmann_json::nlohmann_json)
