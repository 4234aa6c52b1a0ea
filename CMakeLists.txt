cmake_minimum_required(VERSION 3.20)
project(sphdem VERSION 0.1.0 DESCRIPTION "Two-way coupled SPH-DEM solver for fluid-grain flows"
        LANGUAGES C CXX)

include(GNUInstallDirs)
include(CheckLanguage)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPHDEM_BUILD_TESTS "Build the test suite" ON)
option(SPHDEM_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
option(SPHDEM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SPHDEM_TSAN "Build with ThreadSanitizer" OFF)
option(SPHDEM_FORTRAN "Build the Fortran module and host (needs gfortran)" ON)

if(SPHDEM_NATIVE AND NOT SPHDEM_SANITIZE AND NOT SPHDEM_TSAN)
  add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-march=native>)
  # On AMD, vector gathers are slow (microcoded); GCC's tuning for its Zen models avoids them except
  # the 8-wide ones, which only AVX-512 makes (Zen 4 and 5: GCC 12 tunes them as Zen 3). The pair
  # loops gather the neighbours' fields: built without gathers they ran 16 % (matching dam break)
  # and 18 % (default physics) faster on a Zen 5 (tests/benchmarks/README.md). Intel CPUs keep
  # the compiler's choice.
  if(EXISTS /proc/cpuinfo)
    file(STRINGS /proc/cpuinfo sphdem_cpu_vendor REGEX "^vendor_id" LIMIT_COUNT 1)
    if(sphdem_cpu_vendor MATCHES "AuthenticAMD")
      include(CheckCXXCompilerFlag)
      set(sphdem_nogather "-mtune-ctrl=^use_gather_2parts,^use_gather_4parts,^use_gather")
      check_cxx_compiler_flag("${sphdem_nogather}" SPHDEM_HAS_NOGATHER)
      if(SPHDEM_HAS_NOGATHER)
        add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:${sphdem_nogather}>)
      endif()
    endif()
  endif()
endif()
add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-Wall> $<$<COMPILE_LANGUAGE:C,CXX>:-Wextra>)
# sqrt and friends never set errno here, which lets the pair loops vectorise; and no code traps on
# floating-point exceptions (a blow-up is found by the guard's finite checks), which lets GCC turn
# the kernels' "t > 0 ? t : 0" into a select where the target has no masked arithmetic (AVX2:
# without it the pair loops ran scalar, 3 to 4 times slower than on AVX-512)
add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-fno-math-errno> $<$<COMPILE_LANGUAGE:C,CXX>:-fno-trapping-math>)
if(SPHDEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SPHDEM_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# ---- dependencies (all from Debian; utilities/setup-deps.sh installs them) ------------------
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(HDF5 REQUIRED COMPONENTS C)  # FindHDF5 (Debian's 1.10 ships no CMake config)
find_package(OpenMP REQUIRED COMPONENTS C CXX)
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's interpreter sees numpy, h5py, meshio
endif()
find_package(Python3 COMPONENTS Interpreter)

if(NOT TARGET sphdem::hdf5)
  add_library(sphdem_hdf5 INTERFACE)
  target_include_directories(sphdem_hdf5 SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(sphdem_hdf5 INTERFACE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})
  target_compile_definitions(sphdem_hdf5 INTERFACE ${HDF5_DEFINITIONS} ${HDF5_C_DEFINITIONS})
  add_library(sphdem::hdf5 ALIAS sphdem_hdf5)
endif()

if(SPHDEM_FORTRAN)
  check_language(Fortran)
  if(CMAKE_Fortran_COMPILER)
    enable_language(Fortran)
  else()
    message(STATUS "sphdem: no Fortran compiler, the Fortran module is skipped")
    set(SPHDEM_FORTRAN OFF)
  endif()
endif()

# generated public header (version + export macro)
configure_file(capi/include/sphdem.h.in ${PROJECT_BINARY_DIR}/include/sphdem.h @ONLY)

add_subdirectory(lib)
add_subdirectory(capi)
add_subdirectory(utilities)

if(SPHDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
