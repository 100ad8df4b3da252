find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(graindrop_tests
  main.cpp
  support.cpp
  test_collisions.cpp
  test_cohesion.cpp
  test_friction.cpp
  test_energy.cpp
  test_history.cpp
  test_determinism.cpp
  test_scene_errors.cpp
  test_geometry.cpp
  test_hopper.cpp
  test_render.cpp
  test_hard_cases.cpp
  test_analysis.cpp
  test_kernels.cpp
  test_sweep.cpp
  test_wall_forces.cpp
)
target_link_libraries(graindrop_tests PRIVATE graindrop_scene Catch2::Catch2)
target_compile_definitions(graindrop_tests PRIVATE
  GRAINDROP_BINARY="$<TARGET_FILE:graindrop>"
  GRAINDROP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(graindrop_tests graindrop)
if(GRAINDROP_SANITIZE)
  catch_discover_tests(graindrop_tests PROPERTIES ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
else()
  catch_discover_tests(graindrop_tests)
endif()

# Every `#pragma omp simd` loop of the engine vectorised in this build (GCC's report, CMakeLists.txt).
if(GRAINDROP_VECTOR_REPORT)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME kernels_vectorised
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_vectorised.py
                   --report-dir ${GRAINDROP_VECTOR_REPORT_DIR} --source-dir ${PROJECT_SOURCE_DIR})
endif()
