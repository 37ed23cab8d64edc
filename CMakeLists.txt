cmake_minimum_required(VERSION 3.24)

# AUTO builds the CUDA backend where nvcc is found; OFF compiles every kernel with the host
# compiler and runs everything on the CPU backend.
set(AEROBATCH_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO, ON or OFF")
set_property(CACHE AEROBATCH_CUDA PROPERTY STRINGS AUTO ON OFF)
# AUTO builds the MPI scale-out of `aerobatch sweep`, `worlds`, `render` and `track` where CMake
# finds an MPI (mpirun -np R then splits the runs or envs over R ranks); OFF builds without it;
# the single-process path is the same.
set(AEROBATCH_MPI "AUTO" CACHE STRING "Build the MPI scale-out of the CLI: AUTO, ON or OFF")
set_property(CACHE AEROBATCH_MPI PROPERTY STRINGS AUTO ON OFF)
option(AEROBATCH_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(AEROBATCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AEROBATCH_BUILD_BENCH "Build the benchmark programs" ON)

project(aerobatch VERSION 0.1.0 LANGUAGES CXX)

if(AEROBATCH_CUDA STREQUAL "AUTO")
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    set(AEROBATCH_WITH_CUDA ON)
  else()
    set(AEROBATCH_WITH_CUDA OFF)
  endif()
elseif(AEROBATCH_CUDA)
  set(AEROBATCH_WITH_CUDA ON)
else()
  set(AEROBATCH_WITH_CUDA OFF)
endif()

if(AEROBATCH_WITH_CUDA)
  # Hopper by default (sm_90 machine code, so Hopper's own instructions are used); a user's
  # CMAKE_CUDA_ARCHITECTURES or CUDAARCHS wins.
  if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES AND NOT DEFINED ENV{CUDAARCHS})
    set(CMAKE_CUDA_ARCHITECTURES 90)
  endif()
  enable_language(CUDA)
  find_package(CUDAToolkit REQUIRED)
  set(AEROBATCH_KERNEL_LANGUAGE CUDA)
else()
  set(AEROBATCH_KERNEL_LANGUAGE CXX)
endif()
message(STATUS "aerobatch: CUDA backend ${AEROBATCH_WITH_CUDA}")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CUDA_STANDARD 17)
set(CMAKE_CUDA_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
if(AEROBATCH_MPI STREQUAL "AUTO")
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(AEROBATCH_WITH_MPI ON)
  endif()
elseif(AEROBATCH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(AEROBATCH_WITH_MPI ON)
endif()
if(NOT AEROBATCH_WITH_MPI)
  set(AEROBATCH_WITH_MPI OFF)
endif()
message(STATUS "aerobatch: MPI ${AEROBATCH_WITH_MPI}")

# ---- shared compile settings ---------------------------------------------------------------
# Reproducibility: no contraction of a*b+c into FMA on either side (CPU and GPU must agree bit
# for bit), IEEE division and square root on the device (the nvcc defaults, stated).
add_library(aerobatch_flags INTERFACE)
target_compile_features(aerobatch_flags INTERFACE cxx_std_17)
target_compile_definitions(aerobatch_flags INTERFACE
  AEROBATCH_WITH_CUDA=$<BOOL:${AEROBATCH_WITH_CUDA}>)
# The floating-point flags travel to downstream users (kernels compile in their code too); the
# warning flags stay inside this build.
target_compile_options(aerobatch_flags INTERFACE
  "$<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>"
  "$<$<COMPILE_LANGUAGE:CUDA>:--fmad=false;-prec-div=true;-prec-sqrt=true;-ftz=false>"
  "$<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-ffp-contract=off,-fopenmp>"
  # relaxed constexpr lets device code call constexpr std helpers (std::min on ints)
  "$<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr>"
  "$<BUILD_INTERFACE:$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra;-Wshadow>>"
  "$<BUILD_INTERFACE:$<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wextra>>")
if(AEROBATCH_WERROR)
  target_compile_options(aerobatch_flags INTERFACE
    "$<BUILD_INTERFACE:$<$<COMPILE_LANGUAGE:CXX>:-Werror>>"
    "$<BUILD_INTERFACE:$<$<COMPILE_LANGUAGE:CUDA>:-Werror=all-warnings;-Xcompiler=-Werror>>")
endif()
target_link_libraries(aerobatch_flags INTERFACE OpenMP::OpenMP_CXX)

# ---- libraries --------------------------------------------------------------------------------
# kernels/: header-only, device-portable math
add_library(aerobatch_kernels INTERFACE)
target_include_directories(aerobatch_kernels INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/aerobatch>)
target_link_libraries(aerobatch_kernels INTERFACE aerobatch_flags)

# host/: the runtime (backends, buffers, checks, memory, timers, file formats)
add_library(aerobatch_host STATIC
  host/atomic_file.cpp host/backend.cpp host/buffer.cpp host/device_info.cpp host/memory.cpp
  host/npy.cpp host/png.cpp host/timer.cpp)
target_link_libraries(aerobatch_host PUBLIC aerobatch_kernels)
if(AEROBATCH_WITH_CUDA)
  target_link_libraries(aerobatch_host PUBLIC CUDA::cudart)
endif()

# envs/: worlds, the batched EDT and field queries. Sources that launch kernels compile as CUDA.
set(AEROBATCH_ENVS_KERNEL_SOURCES envs/esdf.cpp envs/esdf_plane_runs_cpu.cpp envs/field_query.cpp envs/world_batch.cpp envs/cell_bound.cpp
  envs/corner_quads.cpp envs/esdf_bricks.cpp envs/sensors/depth_camera.cpp)
set(AEROBATCH_ENVS_SOURCES ${AEROBATCH_ENVS_KERNEL_SOURCES} envs/families/params.cpp
  envs/world_export.cpp envs/sensors/camera_pose.cpp envs/maps/named_maps.cpp)
if(AEROBATCH_WITH_CUDA)
  list(APPEND AEROBATCH_ENVS_SOURCES envs/esdf_slab.cu envs/esdf_cluster.cu envs/esdf_runs.cu
    envs/sensors/depth_camera_tiled.cu envs/sensors/depth_texture.cu envs/esdf_texture.cu)
endif()
set_source_files_properties(${AEROBATCH_ENVS_KERNEL_SOURCES} PROPERTIES
  LANGUAGE ${AEROBATCH_KERNEL_LANGUAGE})
add_library(aerobatch_envs STATIC ${AEROBATCH_ENVS_SOURCES})
target_link_libraries(aerobatch_envs PUBLIC aerobatch_host PRIVATE nlohmann_json::nlohmann_json)

# planners/: the RRT family and batched edge checks. Sources that launch kernels compile as CUDA.
set(AEROBATCH_PLANNERS_KERNEL_SOURCES planners/edge_check.cpp planners/rrt.cpp)
set(AEROBATCH_PLANNERS_SOURCES ${AEROBATCH_PLANNERS_KERNEL_SOURCES} planners/plan_events.cpp
  planners/fiber.cpp planners/lockstep_warp.cpp planners/rrt_lockstep.cpp
  planners/stats.cpp)
set_source_files_properties(${AEROBATCH_PLANNERS_KERNEL_SOURCES} PROPERTIES
  LANGUAGE ${AEROBATCH_KERNEL_LANGUAGE})
if(AEROBATCH_WITH_CUDA)
  list(APPEND AEROBATCH_PLANNERS_SOURCES planners/rrt_warp.cu planners/edge_check_lanes.cu
    planners/edge_check_texture.cu planners/edge_check_probe.cu planners/edge_region_order.cu)
endif()
add_library(aerobatch_planners STATIC ${AEROBATCH_PLANNERS_SOURCES})
target_link_libraries(aerobatch_planners PUBLIC aerobatch_envs aerobatch_host)

# the one target downstream projects link
add_library(aerobatch_all INTERFACE)
target_link_libraries(aerobatch_all INTERFACE aerobatch_planners aerobatch_envs aerobatch_host
  aerobatch_kernels)
set_target_properties(aerobatch_all PROPERTIES EXPORT_NAME aerobatch)
add_library(aerobatch::aerobatch ALIAS aerobatch_all)

# ---- the command-line program -------------------------------------------------------------------
add_executable(aerobatch_cli tools/cli/main.cpp tools/cli/args.cpp tools/cli/world_args.cpp tools/cli/cmd_worlds.cpp
  tools/cli/cmd_esdf.cpp tools/cli/cmd_render.cpp tools/cli/cmd_plan.cpp tools/cli/cmd_sweep.cpp
  tools/cli/sweep_plan.cpp tools/cli/sweep_records.cpp tools/cli/sweep_exec.cpp
  tools/cli/sweep_report.cpp tools/cli/sweep_progress.cpp tools/cli/ompl_log.cpp)
set_target_properties(aerobatch_cli PROPERTIES OUTPUT_NAME aerobatch)
# the OMPL benchmark log names the version that wrote it
target_compile_definitions(aerobatch_cli PRIVATE AEROBATCH_VERSION_STRING="${PROJECT_VERSION}")
# MPI is the CLI's alone (sweep, worlds, render, track across ranks); the libraries never see it
target_sources(aerobatch_cli PRIVATE tools/cli/mpi_context.cpp tools/cli/batch_mpi.cpp
  tools/cli/partial_output.cpp)
target_compile_definitions(aerobatch_cli PRIVATE
  AEROBATCH_WITH_MPI=$<BOOL:${AEROBATCH_WITH_MPI}>)
if(AEROBATCH_WITH_MPI)
  target_link_libraries(aerobatch_cli PRIVATE MPI::MPI_CXX)
endif()
target_link_libraries(aerobatch_cli PRIVATE aerobatch::aerobatch CLI11::CLI11
  nlohmann_json::nlohmann_json)

# ---- tests and benchmarks -----------------------------------------------------------------------
if(AEROBATCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AEROBATCH_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- install and the exported package -----------------------------------------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS aerobatch_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS aerobatch_all aerobatch_planners aerobatch_envs aerobatch_host aerobatch_kernels aerobatch_flags
  EXPORT aerobatchTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION include/aerobatch)
install(DIRECTORY kernels host envs planners DESTINATION include/aerobatch
  FILES_MATCHING PATTERN "*.h")
install(EXPORT aerobatchTargets NAMESPACE aerobatch::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aerobatch)
configure_package_config_file(tools/cmake/aerobatchConfig.cmake.in
  ${PROJECT_BINARY_DIR}/aerobatchConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aerobatch)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/aerobatchConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/aerobatchConfig.cmake
  ${PROJECT_BINARY_DIR}/aerobatchConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aerobatch)

# ---- quadrotor dynamics (issue 5): vehicles, batched stepping, minimum-snap trajectories --------
# Kept in its own library (not in the exported package yet); tests, bench and CLI link it.
set(AEROBATCH_DYNAMICS_KERNEL_SOURCES envs/vehicles/quad_batch.cpp)
set_source_files_properties(${AEROBATCH_DYNAMICS_KERNEL_SOURCES} PROPERTIES
  LANGUAGE ${AEROBATCH_KERNEL_LANGUAGE})
add_library(aerobatch_dynamics STATIC ${AEROBATCH_DYNAMICS_KERNEL_SOURCES}
  envs/vehicles/vehicle.cpp envs/vehicles/trajectory_batch.cpp planners/trajectory/min_snap.cpp
  planners/trajectory/reference.cpp)
target_link_libraries(aerobatch_dynamics PUBLIC aerobatch_host)
target_sources(aerobatch_cli PRIVATE tools/cli/cmd_track.cpp)
target_link_libraries(aerobatch_cli PRIVATE aerobatch_dynamics)
