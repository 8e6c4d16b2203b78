find_package(GTest REQUIRED)
include(GoogleTest)

add_library(epc_test_support STATIC support/test_env.cpp support/op_harness.cpp)
target_include_directories(epc_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(epc_test_support PUBLIC epc_engine GTest::gtest)
target_compile_options(epc_test_support PRIVATE ${EPC_WARNINGS})

# gtest_discover_tests flattens a list-valued PROPERTIES entry to its first element (LABELS
# "engine;fast" became "engine", and of ENVIRONMENT only EPC_VALIDATION=1 was left), so labels
# and environment are set by a script that ctest includes after the discovered tests. `list`
# names the variable holding their names.
function(epc_discover name list labels env)
  gtest_discover_tests(${name} TEST_LIST ${list} DISCOVERY_TIMEOUT 60 ${ARGN})
  set(file "${CMAKE_CURRENT_BINARY_DIR}/${list}_properties.cmake")
  set(props "LABELS \"${labels}\"")
  if(env)
    string(APPEND props " ENVIRONMENT \"${env}\"")
  endif()
  file(WRITE "${file}" "if(${list})\n  set_tests_properties(\${${list}} PROPERTIES ${props})\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${file}")
endfunction()

# One executable per folder of the tree it tests; every suite runs on the default Vulkan
# device (lavapipe here) with validation on, and any validation message fails the test.
#
# DISCRETE <gtest filter> registers the filtered tests a second time as "discrete.<Suite>.<Test>"
# with EPC_MEMORY=discrete: tensor memory never host-mapped, every upload and download a staging
# copy, as on a discrete GPU (docs/engine.md, "Memory"). Their only label is "discrete", so that
# `ctest -L discrete` runs the rerun and the other labels (-L fast, -L engine, ...) still select
# exactly the normal suite.
function(epc_test name)
  cmake_parse_arguments(T "" "DISCRETE" "LABELS;SOURCES" ${ARGN})  # LABELS: a list, so multi-value
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE epc_test_support)
  target_compile_options(${name} PRIVATE ${EPC_WARNINGS})
  set(env "EPC_VALIDATION=1;EPC_CACHE_DIR=${CMAKE_BINARY_DIR}/test-cache")
  epc_discover(${name} ${name}_TESTS "${T_LABELS}" "${env}")
  if(T_DISCRETE)
    epc_discover(${name} ${name}_DISCRETE_TESTS "discrete" "${env};EPC_MEMORY=discrete"
      TEST_PREFIX "discrete." TEST_FILTER "${T_DISCRETE}")
  endif()
endfunction()

# The discrete rerun: every test that uses a Vulkan device (engine, ops, hmp, nets, training,
# inference; the whole suite then fits CI's time about six times over).
epc_test(test_engine LABELS "engine;fast" DISCRETE "*" SOURCES
  engine/test_context.cpp engine/test_memory.cpp engine/test_memory_policy.cpp engine/test_kernel_cache.cpp
  engine/test_recorder.cpp engine/test_graph.cpp engine/test_profiler.cpp engine/test_checkpoint.cpp
  engine/test_memory_plan.cpp engine/test_memory_reuse.cpp engine/test_settings.cpp)
target_link_libraries(test_engine PRIVATE nlohmann_json::nlohmann_json)
# The readers of untrusted bytes (docs/reliability.md): the inputs fuzzing found, kept as cases.
target_sources(test_engine PRIVATE engine/test_printable.cpp engine/test_safetensors_read.cpp)
file(GLOB EPC_OP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/test_*.cpp)
epc_test(test_ops LABELS "ops" DISCRETE "*" SOURCES ${EPC_OP_TESTS})
file(GLOB EPC_HMP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hmp/test_*.cpp)
if(EPC_HMP_TESTS)
  epc_test(test_hmp LABELS "hmp" DISCRETE "*" SOURCES ${EPC_HMP_TESTS})
  target_link_libraries(test_hmp PRIVATE epc_hmp)
endif()
file(GLOB EPC_NET_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nets/test_*.cpp)
epc_test(test_nets LABELS "nets;slow" SOURCES ${EPC_NET_TESTS}
  DISCRETE "*")
target_link_libraries(test_nets PRIVATE epc_nets)
# Data: no Vulkan device involved, so the plain gtest main (not epc_test_support's validating one).
function(epc_data_test name lib labels)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ${lib} GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${EPC_WARNINGS})
  target_compile_definitions(${name} PRIVATE EPC_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  epc_discover(${name} ${name}_TESTS "${labels}" "")
endfunction()
file(GLOB EPC_DATA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/data/test_*.cpp)
list(FILTER EPC_DATA_TESTS EXCLUDE REGEX "test_synth")
epc_data_test(test_data epc_data "data;fast" ${EPC_DATA_TESTS})
epc_data_test(test_data_video epc_data_video "data" data/video/test_video.cpp)
epc_test(test_synth LABELS "data;synth;fast" DISCRETE "*" SOURCES data/test_synth_gt.cpp data/test_synth_files.cpp)
target_link_libraries(test_synth PRIVATE epc_data)
target_compile_definitions(test_synth PRIVATE EPC_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
epc_test(test_training LABELS "training;slow" DISCRETE "*" SOURCES engine/test_train_convnet.cpp)

# Evaluation metrics: CPU only (plain gtest main).
file(GLOB EPC_EVAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/test_*.cpp)
if(EPC_EVAL_TESTS AND TARGET epc_eval)
  epc_data_test(test_eval epc_eval "eval;fast" ${EPC_EVAL_TESTS})
  if(TARGET epc-eval)
    add_dependencies(test_eval epc-eval)
    target_compile_definitions(test_eval PRIVATE EPC_EVAL_EXE="$<TARGET_FILE:epc-eval>")
  endif()
endif()
# Inference: the pipeline on lavapipe, and the epc-infer -> epc-eval command lines end to end.
file(GLOB EPC_INFER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/infer/test_*.cpp)
if(EPC_INFER_TESTS AND TARGET epc_infer)
  epc_test(test_infer LABELS "infer" SOURCES ${EPC_INFER_TESTS} DISCRETE "*")
  target_link_libraries(test_infer PRIVATE epc_infer)
  target_compile_definitions(test_infer PRIVATE EPC_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  foreach(app infer eval synth)
    if(TARGET epc-${app})
      add_dependencies(test_infer epc-${app})
      string(TOUPPER ${app} APP)
      target_compile_definitions(test_infer PRIVATE EPC_${APP}_EXE="$<TARGET_FILE:epc-${app}>")
    endif()
  endforeach()
endif()
# Training: short runs of every stage, resume, configs.
file(GLOB EPC_TRAIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/train/test_*.cpp)
if(EPC_TRAIN_TESTS AND TARGET epc_train)
  epc_test(test_train LABELS "train;slow" SOURCES ${EPC_TRAIN_TESTS}
    DISCRETE "*")
  target_link_libraries(test_train PRIVATE epc_train)
  target_compile_definitions(test_train PRIVATE EPC_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
                                                EPC_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
                                                EPC_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")
  foreach(app train synth)
    if(TARGET epc-${app})
      add_dependencies(test_train epc-${app})
      string(TOUPPER ${app} APP)
      target_compile_definitions(test_train PRIVATE EPC_${APP}_EXE="$<TARGET_FILE:epc-${app}>")
    endif()
  endforeach()
endif()

# Data-parallel training: the communicator's local pieces always; with MPI, two-rank runs under
# mpirun (label mpi: in-process trainers on both ranks, and epc-train launched, killed, resumed).
add_executable(test_dist dist/test_communicator.cpp)
target_link_libraries(test_dist PRIVATE epc_dist GTest::gtest_main)
target_compile_options(test_dist PRIVATE ${EPC_WARNINGS})
epc_discover(test_dist test_dist_TESTS "dist;fast" "")
if(MPI_CXX_FOUND AND MPIEXEC_EXECUTABLE AND TARGET epc_train AND TARGET epc-train AND TARGET epc-synth)
  # Root (CI's containers) may run mpirun only when it says so; 2 ranks on 2 cores oversubscribe.
  set(mpi_env "EPC_VALIDATION=1;EPC_CACHE_DIR=${CMAKE_BINARY_DIR}/test-cache;OMPI_ALLOW_RUN_AS_ROOT=1;"
              "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  string(REPLACE ";;" ";" mpi_env "${mpi_env}")
  add_executable(test_mpi_train dist/test_mpi_train.cpp)
  target_include_directories(test_mpi_train PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(test_mpi_train PRIVATE epc_train GTest::gtest)
  target_compile_options(test_mpi_train PRIVATE ${EPC_WARNINGS})
  target_compile_definitions(test_mpi_train PRIVATE EPC_SYNTH_EXE="$<TARGET_FILE:epc-synth>")
  add_dependencies(test_mpi_train epc-synth)
  # DISCRETE: also with EPC_MEMORY=discrete (the gradient sum through staging copies, as on a GPU).
  foreach(t WeightsStayBitwiseEqualAfterEveryStepAndTheLossFalls EqualOneRankAccumulatingTheSameMicroBatches
            ResumeIsBitwiseExactAndNeedsTheSameRanks NonFiniteLossStopsBothRanksWithOneMessage)
    add_test(NAME mpi.TwoRanks.${t} COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe
             $<TARGET_FILE:test_mpi_train> --gtest_filter=TwoRanks.${t})
    set_tests_properties(mpi.TwoRanks.${t} PROPERTIES LABELS "mpi" ENVIRONMENT "${mpi_env}" PROCESSORS 2 TIMEOUT 900)
  endforeach()
  add_test(NAME discrete.mpi.TwoRanks.EqualOneRankAccumulatingTheSameMicroBatches
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe $<TARGET_FILE:test_mpi_train>
                   --gtest_filter=TwoRanks.EqualOneRankAccumulatingTheSameMicroBatches)
  set_tests_properties(discrete.mpi.TwoRanks.EqualOneRankAccumulatingTheSameMicroBatches PROPERTIES
                       LABELS "discrete" ENVIRONMENT "${mpi_env};EPC_MEMORY=discrete" PROCESSORS 2 TIMEOUT 900)

  add_executable(test_mpi_launch dist/test_mpi_launch.cpp)
  target_link_libraries(test_mpi_launch PRIVATE epc_train GTest::gtest_main)
  target_compile_options(test_mpi_launch PRIVATE ${EPC_WARNINGS})
  target_compile_definitions(test_mpi_launch PRIVATE EPC_SYNTH_EXE="$<TARGET_FILE:epc-synth>"
                             EPC_TRAIN_EXE="$<TARGET_FILE:epc-train>" EPC_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(test_mpi_launch epc-synth epc-train)
  epc_discover(test_mpi_launch test_mpi_launch_TESTS "mpi" "${mpi_env}" TEST_PREFIX "mpi.")
endif()
