# EPD-DEM plugin for LAMMPS: builds epdplugin.so (load with `plugin load` or LAMMPS_PLUGIN_PATH)
# and the unit tests of the host-independent physics core.
#
# Point it at LAMMPS headers in one of three ways:
#   -DLAMMPS_HEADERS=<dir with pointers.h>   e.g. the PyPI wheel's site-packages/lammps/include/lammps
#   -DLAMMPS_SOURCE_DIR=<lammps>/src         a LAMMPS source tree (22Jul2025 or newer)
#   -DLAMMPS_ROOT=<install prefix>           a `make install`ed LAMMPS (<prefix>/include/lammps)
# and at mpi.h either with -DMPI_HEADERS=<dir> or through find_package(MPI) (the MPI that LAMMPS
# was built with). The plugin links neither liblammps nor libmpi: the host binary provides both.
cmake_minimum_required(VERSION 3.16)
project(epdplugin VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(LAMMPS_HEADERS "" CACHE PATH "Directory holding the LAMMPS headers (pointers.h, pair.h, ...)")
set(LAMMPS_SOURCE_DIR "" CACHE PATH "LAMMPS source tree (its src/ folder or the tree root)")
set(LAMMPS_ROOT "" CACHE PATH "Install prefix of a LAMMPS with headers in include/lammps")
set(MPI_HEADERS "" CACHE PATH "Directory holding the mpi.h of the MPI library LAMMPS uses")
set(LAMMPS_SIZES "SMALLBIG" CACHE STRING "LAMMPS integer sizes: SMALLBIG, BIGBIG or SMALLSMALL")
set_property(CACHE LAMMPS_SIZES PROPERTY STRINGS SMALLBIG BIGBIG SMALLSMALL)
option(EPD_BUILD_PLUGIN "Build the LAMMPS plugin (off: only the physics core tests)" ON)

# --- host-independent physics core --------------------------------------------------------------
add_library(epd_core INTERFACE)
target_include_directories(epd_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src-plugin/core)
# Eigen (header-only; Debian: libeigen3-dev): the sparse LU of the direct contact solve
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(epd_core INTERFACE Eigen3::Eigen)
# the integrator's algorithm (epd_integrate.h), compiled into each program that uses it
set(EPD_ALGORITHM_SOURCES
  src-plugin/core/epd_assembly.cpp
  src-plugin/core/epd_contacts.cpp
  src-plugin/core/epd_step_control.cpp
  src-plugin/core/epd_advance.cpp
  src-plugin/core/epd_events.cpp
  src-plugin/core/epd_group_substeps.cpp
  src-plugin/core/epd_sleep.cpp
  src-plugin/core/epd_step_solver.cpp
  src-plugin/core/epd_solver_krylov.cpp
  src-plugin/core/epd_solver_direct.cpp)

# C interface of the core for the Python tools (ctypes)
add_library(epdcore SHARED src-plugin/core/epd_core_capi.cpp)
target_link_libraries(epdcore PRIVATE epd_core)
set_target_properties(epdcore PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

enable_testing()
add_executable(epd_core_tests src-plugin/core/tests/test_epd_core.cpp)
target_link_libraries(epd_core_tests PRIVATE epd_core)
target_compile_options(epd_core_tests PRIVATE -Wall -Wextra)
add_test(NAME epd_core_tests COMMAND epd_core_tests)
# the integrator's algorithm on a one-rank serial host (no LAMMPS)
add_executable(epd_algorithm_tests src-plugin/core/tests/test_epd_algorithm.cpp
                                   ${EPD_ALGORITHM_SOURCES})
target_link_libraries(epd_algorithm_tests PRIVATE epd_core)
target_compile_options(epd_algorithm_tests PRIVATE -Wall -Wextra)
add_test(NAME epd_algorithm_tests COMMAND epd_algorithm_tests)
# the whole integrator (epd_integrate.h) on the serial host of src-plugin/core/tests/serial_host.h
add_executable(epd_integrate_tests src-plugin/core/tests/test_epd_integrate.cpp
                                   ${EPD_ALGORITHM_SOURCES})
target_link_libraries(epd_integrate_tests PRIVATE epd_core)
target_compile_options(epd_integrate_tests PRIVATE -Wall -Wextra)
add_test(NAME epd_integrate_tests COMMAND epd_integrate_tests)
# exact sums, partner-order pair sums and symmetric laws (fix epd/integrate reproducible yes)
add_executable(epd_reproducible_tests src-plugin/core/tests/test_epd_reproducible.cpp)
target_link_libraries(epd_reproducible_tests PRIVATE epd_core)
target_compile_options(epd_reproducible_tests PRIVATE -Wall -Wextra)
add_test(NAME epd_reproducible_tests COMMAND epd_reproducible_tests)

# --- LIGGGHTS 3.8 host: build/liggghts-epd --------------------------------------------------------
# Debian's liggghts + libliggghts-dev (headers in include/liggghts, -lliggghts) with Open MPI's
# mpicxx (openmpi-bin, libopenmpi-dev). Never the mpich of the LAMMPS wheel: LIGGGHTS is built
# with Open MPI. Skipped with a message when any part is missing.
option(EPD_BUILD_LIGGGHTS "Build build/liggghts-epd when LIGGGHTS and Open MPI are found" ON)
if(EPD_BUILD_LIGGGHTS)
  find_path(LIGGGHTS_INCLUDE_DIR lammps.h PATH_SUFFIXES liggghts NO_DEFAULT_PATH
            PATHS /usr/include /usr/local/include ${LIGGGHTS_ROOT}/include)
  find_library(LIGGGHTS_LIBRARY liggghts HINTS ${LIGGGHTS_ROOT}/lib)
  find_program(EPD_OPENMPI_CXX NAMES mpicxx.openmpi mpic++.openmpi mpicxx
               PATHS /usr/bin NO_DEFAULT_PATH)
  set(epd_liggghts_missing "")
  if(NOT LIGGGHTS_INCLUDE_DIR OR NOT EXISTS ${LIGGGHTS_INCLUDE_DIR}/pair_gran.h)
    list(APPEND epd_liggghts_missing "LIGGGHTS headers (libliggghts-dev)")
  endif()
  if(NOT LIGGGHTS_LIBRARY)
    list(APPEND epd_liggghts_missing "libliggghts (liggghts)")
  endif()
  if(EPD_OPENMPI_CXX)
    execute_process(COMMAND ${EPD_OPENMPI_CXX} --showme:version OUTPUT_VARIABLE epd_ompi_version
                    ERROR_VARIABLE epd_ompi_version RESULT_VARIABLE epd_ompi_rc)
  endif()
  if(NOT EPD_OPENMPI_CXX OR NOT epd_ompi_version MATCHES "Open MPI")
    list(APPEND epd_liggghts_missing "Open MPI's mpicxx (openmpi-bin, libopenmpi-dev)")
  endif()
  if(epd_liggghts_missing)
    string(REPLACE ";" ", " epd_liggghts_missing "${epd_liggghts_missing}")
    message(STATUS "LIGGGHTS host skipped: no ${epd_liggghts_missing}; build/liggghts-epd is "
                   "not built (apt-get install liggghts libliggghts-dev openmpi-bin libopenmpi-dev)")
  else()
    execute_process(COMMAND ${EPD_OPENMPI_CXX} --showme:incdirs OUTPUT_VARIABLE epd_ompi_inc
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${EPD_OPENMPI_CXX} --showme:libdirs OUTPUT_VARIABLE epd_ompi_libdirs
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${EPD_OPENMPI_CXX} --showme:libs OUTPUT_VARIABLE epd_ompi_libs
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    separate_arguments(epd_ompi_inc)
    separate_arguments(epd_ompi_libdirs)
    separate_arguments(epd_ompi_libs)
    add_executable(liggghts-epd
      src-plugin/liggghts/liggghts_epd_main.cpp
      src-plugin/liggghts/epd_liggghts_common.cpp
      src-plugin/liggghts/fix_epd_field_liggghts.cpp
      src-plugin/liggghts/fix_epd_integrate_liggghts.cpp
      ${EPD_ALGORITHM_SOURCES})
    target_link_libraries(liggghts-epd PRIVATE epd_core ${LIGGGHTS_LIBRARY} ${epd_ompi_libs})
    target_include_directories(liggghts-epd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src-plugin/liggghts
                                                    ${CMAKE_CURRENT_SOURCE_DIR}/src-plugin/shared)
    target_include_directories(liggghts-epd SYSTEM PRIVATE ${LIGGGHTS_INCLUDE_DIR} ${epd_ompi_inc})
    # MPI's C API only (LIGGGHTS uses no MPI C++ bindings)
    target_compile_definitions(liggghts-epd PRIVATE OMPI_SKIP_MPICXX=1)
    target_link_directories(liggghts-epd PRIVATE ${epd_ompi_libdirs})
    target_compile_options(liggghts-epd PRIVATE -Wall -Wextra -Wno-unused-parameter)
    set_target_properties(liggghts-epd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    message(STATUS "LIGGGHTS host: build/liggghts-epd (${LIGGGHTS_LIBRARY}, ${EPD_OPENMPI_CXX})")
  endif()
endif()

if(NOT EPD_BUILD_PLUGIN)
  return()
endif()

# --- LAMMPS headers -----------------------------------------------------------------------------
if(NOT LAMMPS_HEADERS)
  if(LAMMPS_SOURCE_DIR)
    foreach(candidate ${LAMMPS_SOURCE_DIR} ${LAMMPS_SOURCE_DIR}/src)
      if(EXISTS ${candidate}/pointers.h)
        set(LAMMPS_HEADERS ${candidate})
        break()
      endif()
    endforeach()
  elseif(LAMMPS_ROOT)
    set(LAMMPS_HEADERS ${LAMMPS_ROOT}/include/lammps)
  endif()
endif()
if(NOT LAMMPS_HEADERS OR NOT EXISTS ${LAMMPS_HEADERS}/pointers.h)
  message(FATAL_ERROR "LAMMPS headers not found: set LAMMPS_HEADERS, LAMMPS_SOURCE_DIR or "
                      "LAMMPS_ROOT (got '${LAMMPS_HEADERS}')")
endif()
# Debian's liblammps-dev (2022) lacks the neighbor-request API used here and must not be mixed in.
file(READ ${LAMMPS_HEADERS}/neighbor.h neighbor_header)
if(NOT neighbor_header MATCHES "add_request")
  message(FATAL_ERROR "${LAMMPS_HEADERS} is an old LAMMPS; 22Jul2025 or newer is required")
endif()
message(STATUS "LAMMPS headers: ${LAMMPS_HEADERS} (LAMMPS_${LAMMPS_SIZES})")

# --- MPI headers --------------------------------------------------------------------------------
if(MPI_HEADERS)
  if(NOT EXISTS ${MPI_HEADERS}/mpi.h)
    message(FATAL_ERROR "MPI_HEADERS=${MPI_HEADERS} has no mpi.h")
  endif()
  set(epd_mpi_include ${MPI_HEADERS})
else()
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(epd_mpi_include ${MPI_CXX_INCLUDE_DIRS})
endif()
message(STATUS "MPI headers: ${epd_mpi_include}")

add_library(epdplugin MODULE
  src-plugin/lammps/epd_plugin.cpp
  src-plugin/lammps/epd_lammps_common.cpp
  src-plugin/lammps/fix_epd_field.cpp
  src-plugin/lammps/fix_epd_integrate.cpp
  ${EPD_ALGORITHM_SOURCES})
target_link_libraries(epdplugin PRIVATE epd_core)
if(LAMMPS_SIZES STREQUAL "BIGBIG")
  target_compile_definitions(epdplugin PRIVATE EPD_TAG_INT64)    # epd::tag_t = tagint
endif()
target_include_directories(epdplugin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src-plugin/lammps
                                             ${CMAKE_CURRENT_SOURCE_DIR}/src-plugin/shared
                                             ${LAMMPS_HEADERS} ${epd_mpi_include})
target_compile_definitions(epdplugin PRIVATE LAMMPS_${LAMMPS_SIZES})
target_compile_options(epdplugin PRIVATE -Wall -Wextra -Wno-unused-parameter)
set_target_properties(epdplugin PROPERTIES PREFIX "" SUFFIX ".so"
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
