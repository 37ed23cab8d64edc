add_executable(bench_esdf bench_esdf.cpp)
target_link_libraries(bench_esdf PRIVATE aerobatch::aerobatch nlohmann_json::nlohmann_json CLI11::CLI11)
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE aerobatch::aerobatch nlohmann_json::nlohmann_json CLI11::CLI11)
