# A minimal consumer of the installed aerobatch package (.ci/run builds and runs it):
#   cmake --install build --prefix P
#   cmake -S tests/downstream -B B -DCMAKE_PREFIX_PATH=P && cmake --build B && B/aerobatch_downstream
cmake_minimum_required(VERSION 3.24)
project(aerobatch_downstream LANGUAGES CXX)

find_package(aerobatch CONFIG REQUIRED)
message(STATUS "aerobatch ${aerobatch_VERSION} from ${aerobatch_DIR} (CUDA: ${AEROBATCH_WITH_CUDA})")

add_executable(aerobatch_downstream main.cpp)
target_compile_features(aerobatch_downstream PRIVATE cxx_std_17)
target_link_libraries(aerobatch_downstream PRIVATE aerobatch::aerobatch)
