cmake_minimum_required(VERSION 3.25)
project(graindrop VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRAINDROP_WERROR "Treat warnings as errors" ON)
option(GRAINDROP_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
option(GRAINDROP_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(GRAINDROP_TESTS "Build the tests" ON)

find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_package(OpenMP REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unknown-pragmas)
# sqrt without errno, so that the contact kernels vectorise (graindrop never reads errno), and arithmetic
# that never traps (graindrop enables no floating-point exception): GCC moves work used under a condition
# into that branch, and without masked arithmetic (AVX2) it may then not speculate it back, which left the
# laws' passes scalar. Neither option changes a value: no reassociation, no finite-math assumption.
add_compile_options(-fno-math-errno -fno-trapping-math)
if(GRAINDROP_WERROR)
  add_compile_options(-Werror)
endif()
if(GRAINDROP_NATIVE)
  add_compile_options(-march=native)
endif()
if(GRAINDROP_SANITIZE)
  # GCC 12's -Wmaybe-uninitialized reports false positives in libstdc++'s <regex> (from Catch2) under the
  # sanitizers' instrumentation.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# ---- The engine: no renderer, no command line ----------------------------------------------------------
add_library(graindrop_engine STATIC
  src/core/grains.cpp
  src/collision/bullet_world.cpp
  src/collision/node_pool.cpp
  src/collision/stl.cpp
  src/contact/contact_table.cpp
  src/solver/integrator.cpp
  src/solver/world.cpp
)
target_include_directories(graindrop_engine PUBLIC src)
# PkgConfig::BULLET carries -DBT_USE_DOUBLE_PRECISION; its headers are system headers (no warnings).
target_link_libraries(graindrop_engine PUBLIC PkgConfig::BULLET OpenMP::OpenMP_CXX)
# GCC's vectorisation report of the sources that hold `#pragma omp simd` loops, one file each in
# build/vectorisation, which the test kernels_vectorised reads (tests/check_vectorised.py): a flag or a
# compiler that leaves a contact law's pass scalar fails the tests. GCC appends to such a file, so the
# engine's compiles run through scripts/fresh-report, which removes it first. Only for GCC's Release builds
# for this machine (-march=native): the sanitizers' instrumentation and -O0 change what vectorises, and a
# generic x86-64 build leaves the laws' passes scalar (the kernels are written for AVX2 or wider).
set(GRAINDROP_VECTOR_REPORT_DIR ${CMAKE_BINARY_DIR}/vectorisation)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_BUILD_TYPE STREQUAL "Release" AND GRAINDROP_NATIVE
   AND NOT GRAINDROP_SANITIZE)
  set(GRAINDROP_VECTOR_REPORT ON)
  file(MAKE_DIRECTORY ${GRAINDROP_VECTOR_REPORT_DIR})
  foreach(source src/solver/world.cpp)  # instantiates the contact kernels (src/contact/kernels.hpp)
    get_filename_component(name ${source} NAME)
    set_property(SOURCE ${source} APPEND PROPERTY COMPILE_OPTIONS
                 -fopt-info-vec-optimized-missed=${GRAINDROP_VECTOR_REPORT_DIR}/${name}.txt)
  endforeach()
  set_property(TARGET graindrop_engine PROPERTY CXX_COMPILER_LAUNCHER
               ${PROJECT_SOURCE_DIR}/scripts/fresh-report ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# ---- Analysis and the offscreen renderer (they read snapshots; the engine never includes them) ----------
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(graindrop_analysis STATIC
  src/analysis/neighbours.cpp
  src/analysis/observables.cpp
  src/analysis/stream.cpp
)
target_include_directories(graindrop_analysis PUBLIC src)  # core/ headers only: no engine code
target_link_libraries(graindrop_analysis PUBLIC Eigen3::Eigen)
add_library(graindrop_render STATIC
  src/render/font.cpp
  src/render/png.cpp
  src/render/renderer.cpp
  src/render/views.cpp
)
target_include_directories(graindrop_render PUBLIC src)
target_compile_definitions(graindrop_render PRIVATE GRAINDROP_SOURCE_SHADERS="${PROJECT_SOURCE_DIR}/shaders")
find_package(Threads REQUIRED)
target_link_libraries(graindrop_render PUBLIC graindrop_analysis PkgConfig::OSMESA PkgConfig::PNG Threads::Threads)

# ---- Scenes, outputs and the command line ---------------------------------------------------------------
add_library(graindrop_scene STATIC
  src/scene/units.cpp
  src/scene/scene.cpp
  src/scene/fill.cpp
  src/scene/build.cpp
  src/scene/hopper.cpp
  src/io/output.cpp
  src/io/checkpoint.cpp
  src/io/h5md.cpp
  src/cli/render_command.cpp
  src/cli/analyze_command.cpp
  src/cli/run_command.cpp
)
target_link_libraries(graindrop_scene PUBLIC graindrop_engine graindrop_analysis graindrop_render
                      tomlplusplus::tomlplusplus CLI11::CLI11 PkgConfig::HDF5)
target_compile_definitions(graindrop_scene PRIVATE GRAINDROP_SOURCE_SCRIPTS="${PROJECT_SOURCE_DIR}/scripts")

add_executable(graindrop src/cli/main.cpp)
target_link_libraries(graindrop PRIVATE graindrop_scene)
# The shaders travel with the binary (build/shaders), and are installed beside it.
add_custom_command(TARGET graindrop POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/shaders $<TARGET_FILE_DIR:graindrop>/shaders
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/scripts/plot_analysis.py $<TARGET_FILE_DIR:graindrop>/scripts/plot_analysis.py)

install(TARGETS graindrop RUNTIME DESTINATION bin)
install(DIRECTORY shaders/ DESTINATION share/graindrop/shaders)
install(FILES scripts/plot_analysis.py DESTINATION share/graindrop/scripts)

if(GRAINDROP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- Benchmarks (not tests) -------------------------------------------------------------------------------
add_executable(graindrop_render_bench EXCLUDE_FROM_ALL bench/render/render_bench.cpp)
target_link_libraries(graindrop_render_bench PRIVATE graindrop_render)
add_executable(graindrop_analysis_bench EXCLUDE_FROM_ALL bench/analysis/analysis_bench.cpp)
target_link_libraries(graindrop_analysis_bench PRIVATE graindrop_scene)
add_executable(graindrop_oblique_bench EXCLUDE_FROM_ALL bench/oblique/oblique_bench.cpp)
target_link_libraries(graindrop_oblique_bench PRIVATE graindrop_engine)
