# sphdem tests. Labels: capi core validation case abi install fortran python.
find_path(CMOCKA_INCLUDE_DIR cmocka.h REQUIRED)
find_library(CMOCKA_LIBRARY cmocka REQUIRED)
if(NOT TARGET CMocka::CMocka)
  # CMocka 1.1.5 ships no imported target: wrap it in our own
  add_library(CMocka::CMocka UNKNOWN IMPORTED)
  set_target_properties(CMocka::CMocka PROPERTIES
    IMPORTED_LOCATION ${CMOCKA_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${CMOCKA_INCLUDE_DIR})
endif()

# sanitizers slow the code down several times: the time limits (not any tolerance) scale with it
set(SPHDEM_TIMEOUT_SCALE 1)
if(SPHDEM_SANITIZE OR SPHDEM_TSAN)
  set(SPHDEM_TIMEOUT_SCALE 4)
endif()
math(EXPR SPHDEM_TIMEOUT_CAPI "120 * ${SPHDEM_TIMEOUT_SCALE}")
math(EXPR SPHDEM_TIMEOUT_CORE "300 * ${SPHDEM_TIMEOUT_SCALE}")

# Python loading an ASan-instrumented libsphdem needs the ASan runtime first in the process, and
# libstdc++ with it (ASan's __cxa_throw interceptor must find the real one); Python's own
# allocations are not ours, so leak detection is off there
set(SPHDEM_PY_PRELOAD "")
if(SPHDEM_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_rt OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE stdcxx OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(SPHDEM_PY_PRELOAD "LD_PRELOAD=${asan_rt}:${stdcxx};ASAN_OPTIONS=detect_leaks=0")
endif()

# C tests through the public ABI only
function(sphdem_capi_test name)
  add_executable(${name} capi/${name}.c)
  target_link_libraries(${name} PRIVATE sphdem::sphdem CMocka::CMocka m)
  target_compile_options(${name} PRIVATE -Werror)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS capi TIMEOUT ${SPHDEM_TIMEOUT_CAPI})
endfunction()

# C++ tests of the core (link the static core directly)
function(sphdem_core_test name)
  add_executable(${name} core/${name}.cpp)
  target_link_libraries(${name} PRIVATE sphdem_core sphdem::hdf5 CMocka::CMocka)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  # PROCESSORS 2: the core tests run OpenMP on every core; two of them side by side made each
  # parallel region wait for a descheduled thread (c212: 10 s alone, 196 s beside another test)
  set_tests_properties(${name} PROPERTIES LABELS core TIMEOUT ${SPHDEM_TIMEOUT_CORE} PROCESSORS 2)
endfunction()

# Short validation runs through the ABI
function(sphdem_validation_test name)
  add_executable(${name} validation/${name}.cpp)
  target_link_libraries(${name} PRIVATE sphdem::sphdem CMocka::CMocka)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  # uses both cores: never run beside another test (OpenMP threads would oversubscribe)
  set_tests_properties(${name} PROPERTIES LABELS validation TIMEOUT 1200 PROCESSORS 2)
endfunction()

sphdem_capi_test(t100-version)
sphdem_capi_test(t101-lifecycle)
sphdem_capi_test(t102-errors)
sphdem_capi_test(t103-fields)
sphdem_capi_test(t104-failure)
sphdem_capi_test(t105-side-by-side)
target_link_libraries(t105-side-by-side PRIVATE pthread)

sphdem_core_test(c200-kernel)
sphdem_core_test(c201-neighbours)
sphdem_core_test(c202-conservation)
sphdem_core_test(c203-threads)
sphdem_core_test(c210-contacts)
sphdem_core_test(c211-momentum)
sphdem_core_test(c212-grain-only)
sphdem_core_test(c213-effects)
sphdem_core_test(c214-dem-models)
sphdem_core_test(c216-contact-list)
sphdem_core_test(c215-coupling-models)
# (through the ABI: whole runs compared, as a host sees them)
add_executable(c217-neighbour-reuse core/c217-neighbour-reuse.cpp)
target_link_libraries(c217-neighbour-reuse PRIVATE sphdem::sphdem CMocka::CMocka)
target_include_directories(c217-neighbour-reuse PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME c217-neighbour-reuse COMMAND c217-neighbour-reuse)
set_tests_properties(c217-neighbour-reuse PROPERTIES LABELS core TIMEOUT ${SPHDEM_TIMEOUT_CORE} PROCESSORS 2)

# (through the ABI, as a host sees a failed allocation; the test replaces the global operator new)
add_executable(c218-out-of-memory core/c218-out-of-memory.cpp)
target_link_libraries(c218-out-of-memory PRIVATE sphdem::sphdem CMocka::CMocka)
target_include_directories(c218-out-of-memory PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME c218-out-of-memory COMMAND c218-out-of-memory)
set_tests_properties(c218-out-of-memory PROPERTIES LABELS core TIMEOUT ${SPHDEM_TIMEOUT_CORE} PROCESSORS 2)

sphdem_validation_test(v300-hydrostatic)
sphdem_validation_test(v301-poiseuille)
sphdem_validation_test(v310-sedimentation)
sphdem_validation_test(v320-stability)
sphdem_validation_test(v330-packed-bed)
sphdem_validation_test(v331-hindered-settling)

# ---- ABI checks --------------------------------------------------------------------------------
# The exported dynamic symbols must equal the committed list (a change to the ABI is deliberate).
add_test(NAME abi-symbols
  COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:sphdem> -DLIST=${CMAKE_CURRENT_SOURCE_DIR}/abi/symbols.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/abi/check_symbols.cmake)
set_tests_properties(abi-symbols PROPERTIES LABELS abi)
# The public header compiles as strict C99 with warnings as errors (no C++ or Eigen leaks).
add_test(NAME abi-header-c99
  COMMAND ${CMAKE_C_COMPILER} -std=c99 -pedantic -Wall -Wextra -Werror -fsyntax-only
          -I${PROJECT_BINARY_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/abi/header_c99.c)
set_tests_properties(abi-header-c99 PROPERTIES LABELS abi)

add_subdirectory(benchmarks)
add_subdirectory(python)

# ---- case workflow ------------------------------------------------------------------------------
set(SPHDEM_CASE_ENV "SPHDEM_BIN=${PROJECT_BINARY_DIR}/bin;SPHDEM_CASES=${PROJECT_SOURCE_DIR}/cases")
add_test(NAME case-bad-inputs COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/bad_inputs.sh ${CMAKE_CURRENT_BINARY_DIR}/casework)
add_test(NAME case-restart COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/restart.sh ${CMAKE_CURRENT_BINARY_DIR}/casework singleParticleSedimentation 0.004 0.0025)
# a fluid-only case: its neighbour structure is reused across steps (neighbourSkin), and rebuilt after
# each write so that a restart continues the same sums
add_test(NAME case-restart-fluid COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/restart.sh ${CMAKE_CURRENT_BINARY_DIR}/casework damBreak 0.02 0.01
         system/seedDict:fluid/spacing=0.0075)
# the same with densityIntegration trapezoidal: the density's rate of the last force pass, written
# with the state, starts the restarted step's prediction
add_test(NAME case-restart-trapezoidal COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/restart.sh ${CMAKE_CURRENT_BINARY_DIR}/casework damBreak 0.02 0.01
         system/seedDict:fluid/density=uniform system/sphSchemes:smoothingLength=constant
         system/sphSchemes:hFactor=1.3 system/sphSchemes:densityIntegration=trapezoidal
         "constant/physicsProperties:effects=(fluid artificialViscosity gravity walls)" constant/physicsProperties:artificialViscosity/alpha=0.25)
set_tests_properties(case-bad-inputs case-restart case-restart-fluid case-restart-trapezoidal PROPERTIES LABELS case ENVIRONMENT "${SPHDEM_CASE_ENV}" TIMEOUT 300)
set_tests_properties(case-restart-trapezoidal PROPERTIES ENVIRONMENT "${SPHDEM_CASE_ENV};RESTART_NAME=trapezoidal")
set_tests_properties(case-restart case-restart-fluid case-restart-trapezoidal PROPERTIES PROCESSORS 1)
# The keyword reference is generated from the declarations: the committed copy must not drift.
add_test(NAME case-keyword-reference
  COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:sphdemKeywords> -DREF=${PROJECT_SOURCE_DIR}/utilities/KEYWORDS.md
          -P ${CMAKE_CURRENT_SOURCE_DIR}/case/check_keywords.cmake)
set_tests_properties(case-keyword-reference PROPERTIES LABELS case)

# ---- hosts and the installed package ------------------------------------------------------------
add_test(NAME host-c COMMAND sps_host_c)
set_tests_properties(host-c PROPERTIES LABELS capi PROCESSORS 2)
if(SPHDEM_FORTRAN)
  add_test(NAME host-fortran COMMAND sps_host_f)
  set_tests_properties(host-fortran PROPERTIES LABELS fortran PROCESSORS 2)
  add_test(NAME install-consumer COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer.sh ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/consumer)
  set(consumer_env "")
  if(SPHDEM_SANITIZE)
    set(consumer_env "SPHDEM_CONSUMER_FLAGS=-fsanitize=address,undefined;SPHDEM_PY_PRELOAD=${asan_rt}:${stdcxx}")
  endif()
  set_tests_properties(install-consumer PROPERTIES LABELS install PROCESSORS 2 TIMEOUT 300 ENVIRONMENT "${consumer_env}")
endif()
if(Python3_EXECUTABLE)
  add_test(NAME host-python COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/capi/examples/sps_host.py)
  set_tests_properties(host-python PROPERTIES LABELS python PROCESSORS 2 ENVIRONMENT "SPHDEM_LIBRARY=$<TARGET_FILE:sphdem>;${SPHDEM_PY_PRELOAD}")
endif()
# seed -> run -> post -> compare, on small versions of the cases
function(sphdem_chain_test name case)
  add_test(NAME case-chain-${name} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/chain.sh ${CMAKE_CURRENT_BINARY_DIR}/casework ${case} ${ARGN})
  set_tests_properties(case-chain-${name} PROPERTIES LABELS case ENVIRONMENT "${SPHDEM_CASE_ENV};CHAIN_NAME=${name}" TIMEOUT 600 PROCESSORS 2)
endfunction()
sphdem_chain_test(sps singleParticleSedimentation --expect-pass)
sphdem_chain_test(hydrostatic hydrostaticColumn --expect-pass)
sphdem_chain_test(dambreak damBreak system/seedDict:fluid/spacing=0.0075 system/controlDict:endTime=0.12)
# the whole case (a/20, to T = 3.5) in the peer's numerics with densityIntegration trapezoidal (one pair pass
# a step): its front must meet Martin & Moyce as the case's own numerics do
sphdem_chain_test(dambreak-trapezoidal damBreak --expect-pass system/seedDict:fluid/density=uniform
                  system/sphSchemes:smoothingLength=constant system/sphSchemes:hFactor=1.3 system/sphSchemes:densityIntegration=trapezoidal
                  "constant/physicsProperties:effects=(fluid artificialViscosity gravity walls)"
                  constant/physicsProperties:artificialViscosity/alpha=0.25)
sphdem_chain_test(porousblock constantPorosityBlock system/controlDict:endTime=0.006)
# one point of the sweep (its Allrun runs eps 0.6 ... 1.0 at h/d = 2 and 6)
# at h/d = 6 the block falls too fast, as the paper reports (the full sweep measures +12.0 % at eps = 0.8,
# cases/constantPorosityBlock/reference/): the test holds that sign and bounds it
set_property(TEST case-chain-porousblock APPEND PROPERTY ENVIRONMENT "CPB_HD=6" "CPB_EPS=0.8"
             "CHAIN_CHECK=porousBlockSweep.csv relative_error 0.0 0.2")
sphdem_chain_test(rayleightaylor rayleighTaylor system/seedDict:fluid/spacing=4e-4 system/controlDict:endTime=0.006 system/controlDict:writeInterval=0.0005
                  system/controlDict:functions/mode/windowStart=0.003 system/controlDict:functions/mode/windowEnd=0.006)

# ---- fuzz regressions: every input that ever broke a reader stays a test ----------------------
foreach(target dictionary particles)
  add_executable(replay_${target} fuzz/replay.cpp fuzz/fuzz_${target}.cpp)
  target_link_libraries(replay_${target} PRIVATE sphdem_core sphdem::hdf5)
  add_test(NAME fuzz-replay-${target} COMMAND replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions)
  set_tests_properties(fuzz-replay-${target} PROPERTIES LABELS core TIMEOUT ${SPHDEM_TIMEOUT_CAPI})
endforeach()

# ---- reliability: kills, stop signals, full and read-only disks, exact restart with contacts -----
foreach(rel kill_restart stop_signal write_failure)
  add_test(NAME reliability-${rel} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/reliability/${rel}.sh ${CMAKE_CURRENT_BINARY_DIR}/reliabilitywork)
  set_tests_properties(reliability-${rel} PROPERTIES LABELS reliability ENVIRONMENT "${SPHDEM_CASE_ENV}" TIMEOUT 300 PROCESSORS 2)
endforeach()
# a coupled case with contacts: the single-particle case plus a grain resting on the floor and a
# grain pressed onto it (grain-grain and grain-plane contacts from the start), two-way coupled
add_test(NAME reliability-restart-contacts COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/case/restart.sh ${CMAKE_CURRENT_BINARY_DIR}/reliabilitywork
         singleParticleSedimentation 0.004 0.0025
         "constant/physicsProperties:effects=(fluid viscosity gravity walls damping grains contacts coupling drag twoWay)"
         "constant/physicsProperties:contacts/stiffness=1e-3"
         "constant/physicsProperties:contacts/planes/floor/point=(0 0 0)"
         "constant/physicsProperties:contacts/planes/floor/normal=(0 0 1)"
         "system/seedDict:grains/regions/low/type=point" "system/seedDict:grains/regions/low/position=(0.002 0.002 4.5e-5)"
         "system/seedDict:grains/regions/pair/type=point" "system/seedDict:grains/regions/pair/position=(0.002 0.002 1.4e-4)")
set_tests_properties(reliability-restart-contacts PROPERTIES LABELS reliability ENVIRONMENT "${SPHDEM_CASE_ENV}" TIMEOUT 300 PROCESSORS 1)
add_test(NAME reliability-bad-input-corpus COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/reliability/bad_input_corpus.sh ${CMAKE_CURRENT_BINARY_DIR}/reliabilitywork)
set_tests_properties(reliability-bad-input-corpus PROPERTIES LABELS reliability ENVIRONMENT "${SPHDEM_CASE_ENV}" TIMEOUT 600)
