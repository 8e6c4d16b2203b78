find_package(GTest REQUIRED)
include(GoogleTest)

add_library(epc_test_support STATIC support/test_env.cpp support/op_harness.cpp)
target_include_directories(epc_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(epc_test_support PUBLIC epc_engine GTest::gtest)
target_compile_options(epc_test_support PRIVATE ${EPC_WARNINGS})

# The sanitizer stage (scripts/sanitize.sh; docs/reliability.md, "Sanitizers and CI") runs the
# tests labelled "sanitize": whole CPU-only suites (the label in their list) and, of a device
# suite, the tests whose name matches its SANITIZE regex. The target epc_sanitize_tests builds
# exactly the executables holding them. In an EPC_SANITIZE build every test also gets the
# sanitizer options; those of the device suites preload the (uninstrumented) Vulkan validation
# layer and lavapipe, so that they stay mapped after the loader's dlclose and LeakSanitizer can
# name them in its stacks: tests/sanitize/lsan.supp suppresses the validation layer's own leaks
# by that name, and leak detection stays on for everything else (docs/reliability.md).
add_custom_target(epc_sanitize_tests)
set(EPC_SANITIZER_ENV "")
set(EPC_SANITIZER_DEVICE_ENV "")
if(EPC_SANITIZE)
  set(asan "detect_leaks=1:strict_init_order=1:check_initialization_order=1:detect_stack_use_after_return=1")
  set(rest "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/sanitize/lsan.supp:print_suppressions=0"
           "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  set(EPC_SANITIZER_ENV "ASAN_OPTIONS=${asan}" ${rest})
  # verify_asan_link_order=0: the preloaded libraries come before libasan in the link order.
  set(EPC_SANITIZER_DEVICE_ENV "ASAN_OPTIONS=${asan}:verify_asan_link_order=0" ${rest}
      "LD_PRELOAD=libVkLayer_khronos_validation.so:libvulkan_lvp.so")
endif()

# gtest_discover_tests flattens a list-valued PROPERTIES entry to its first element (LABELS
# "engine;fast" became "engine", and of ENVIRONMENT only EPC_VALIDATION=1 was left), so labels
# and environment are set by a script that ctest includes after the discovered tests. `list`
# names the variable holding their names. SANITIZE <regex>: the matching tests also get the
# label "sanitize" (anchored at the start of "Suite.Test"; bracket-quoted, so no escaping).
function(epc_discover name list labels env)
  cmake_parse_arguments(D "" "SANITIZE" "" ${ARGN})
  gtest_discover_tests(${name} TEST_LIST ${list} DISCOVERY_TIMEOUT 60 ${D_UNPARSED_ARGUMENTS})
  if(labels MATCHES "(^|;)sanitize(;|$)" OR D_SANITIZE)
    add_dependencies(epc_sanitize_tests ${name})
  endif()
  set(file "${CMAKE_CURRENT_BINARY_DIR}/${list}_properties.cmake")
  set(props "LABELS \"${labels}\"")
  if(env)
    string(APPEND props " ENVIRONMENT \"${env}\"")
  endif()
  set(script "if(${list})\n  set_tests_properties(\${${list}} PROPERTIES ${props})\n")
  if(D_SANITIZE)
    string(APPEND script "  set(sanitized \"\")\n  foreach(t IN LISTS ${list})\n"
                         "    if(t MATCHES [=[^(${D_SANITIZE})]=])\n      list(APPEND sanitized \${t})\n    endif()\n"
                         "  endforeach()\n  if(sanitized)\n"
                         "    set_tests_properties(\${sanitized} PROPERTIES LABELS \"${labels};sanitize\")\n"
                         "  endif()\n")
  endif()
  string(APPEND script "endif()\n")
  file(WRITE "${file}" "${script}")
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
#
# SANITIZE <regex> labels the matching tests "sanitize" (see epc_discover).
function(epc_test name)
  cmake_parse_arguments(T "" "DISCRETE;SANITIZE" "LABELS;SOURCES" ${ARGN})  # LABELS: a list, so multi-value
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE epc_test_support)
  target_compile_options(${name} PRIVATE ${EPC_WARNINGS})
  set(env "EPC_VALIDATION=1;EPC_CACHE_DIR=${CMAKE_BINARY_DIR}/test-cache" ${EPC_SANITIZER_DEVICE_ENV})
  set(sanitize "")
  if(T_SANITIZE)
    set(sanitize SANITIZE "${T_SANITIZE}")
  endif()
  epc_discover(${name} ${name}_TESTS "${T_LABELS}" "${env}" ${sanitize})
  if(T_DISCRETE)
    epc_discover(${name} ${name}_DISCRETE_TESTS "discrete" "${env};EPC_MEMORY=discrete"
      TEST_PREFIX "discrete." TEST_FILTER "${T_DISCRETE}")
  endif()
endfunction()

# The discrete rerun: every test that uses a Vulkan device (engine, ops, hmp, nets, training,
# inference; the whole suite then fits CI's time about six times over).
# The sanitizer stage runs the engine suite whole and the ops that are quick under ASan (about
# 20 s of the suite's 7 min there): every op family but the slow correlation, elementwise
# gradient checks, conv2d shape sweeps and warps of the flow.
epc_test(test_engine LABELS "engine;fast;sanitize" DISCRETE "*" SOURCES
  engine/test_context.cpp engine/test_memory.cpp engine/test_memory_policy.cpp engine/test_kernel_cache.cpp
  engine/test_recorder.cpp engine/test_graph.cpp engine/test_profiler.cpp engine/test_checkpoint.cpp
  engine/test_memory_plan.cpp engine/test_memory_reuse.cpp engine/test_settings.cpp
  engine/test_atomic_file.cpp)
target_link_libraries(test_engine PRIVATE nlohmann_json::nlohmann_json)
# The readers of untrusted bytes (docs/reliability.md): the inputs fuzzing found, kept as cases.
target_sources(test_engine PRIVATE engine/test_printable.cpp engine/test_safetensors_read.cpp)
file(GLOB EPC_OP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ops/test_*.cpp)
epc_test(test_ops LABELS "ops" DISCRETE "*" SOURCES ${EPC_OP_TESTS}
  SANITIZE "Reduce[.]|AvgPool[.]|Concat[.]|Resize[.]|Adam[.]|BatchNorm[.]|Conv2dErrors[.]|Conv2dSlices[.]|Conv2dRelu[.]|Conv2dLeakyRelu[.]|Conv2dAutograd[.]|ConvTranspose2d[.]|GridSample[.]")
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
  epc_discover(${name} ${name}_TESTS "${labels}" "${EPC_SANITIZER_ENV}")
endfunction()
file(GLOB EPC_DATA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/data/test_*.cpp)
list(FILTER EPC_DATA_TESTS EXCLUDE REGEX "test_synth")
epc_data_test(test_data epc_data "data;fast;sanitize" ${EPC_DATA_TESTS})
epc_data_test(test_data_video epc_data_video "data" data/video/test_video.cpp)
epc_test(test_synth LABELS "data;synth;fast" DISCRETE "*" SOURCES data/test_synth_gt.cpp data/test_synth_files.cpp)
target_link_libraries(test_synth PRIVATE epc_data)
target_compile_definitions(test_synth PRIVATE EPC_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
epc_test(test_training LABELS "training;slow" DISCRETE "*" SOURCES engine/test_train_convnet.cpp)

# Evaluation metrics: CPU only (plain gtest main).
file(GLOB EPC_EVAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/test_*.cpp)
if(EPC_EVAL_TESTS AND TARGET epc_eval)
  epc_data_test(test_eval epc_eval "eval;fast;sanitize" ${EPC_EVAL_TESTS})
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
  # Not rerun with discrete memory: CrashSafety runs epc-train processes (device-side it repeats Train.*).
  epc_test(test_train LABELS "train;slow" SOURCES ${EPC_TRAIN_TESTS}
    DISCRETE "-CrashSafety.*" SANITIZE "TrainConfig[.]|ConfigFiles[.]|ModelConfig[.]")  # sanitizer stage: the configs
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
epc_discover(test_dist test_dist_TESTS "dist;fast;sanitize" "${EPC_SANITIZER_ENV}")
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
