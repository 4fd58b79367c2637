# thermoform::sim: the offline simulation. Depends on no other component but base.
# include/thermoform/sim/ is the API (plan, plan options, profiles, errors, calibration, bench);
# src/<concern>/ holds everything else, one folder per concern (docs/architecture.md). Sources are
# globbed so that adding a file never touches this list.
file(GLOB_RECURSE THERMOFORM_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_sim ${THERMOFORM_SIM_SOURCES})
add_library(thermoform::sim ALIAS thermoform_sim)
target_include_directories(thermoform_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(thermoform_sim PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_sim
  PUBLIC thermoform::base Eigen3::Eigen Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE thermoform::warnings OpenMeshCore CGAL::CGAL fmt::fmt
          PNG::PNG JPEG::JPEG TIFF::TIFF PkgConfig::CAIRO ${LIB3MF_LIBRARY}
          PkgConfig::LCMS2 TinyGLTF::TinyGLTF PkgConfig::OSMESA ${METIS_LIBRARY})
set_source_files_properties(src/kit/kit_files.cpp src/mesh/threemf_model_file.cpp
  PROPERTIES COMPILE_OPTIONS "-isystem;${LIB3MF_INCLUDE_DIR}")
# The numeric kernels at -O3 where the build optimises: GCC 12 unrolls and vectorises the element and
# factorisation loops further, and a forming takes about 8 % less time at 2.5k and 10k triangles and
# 3-9 % less at 40k (docs/sim.md, "The numeric kernels at -O3"). Without
# -ffast-math the arithmetic is the same IEEE operations in the same order, so the results are those
# of -O2 bit for bit. Not the whole library: -O3 also raises GCC 12's false maybe-uninitialized
# warnings on std::string members elsewhere.
file(GLOB THERMOFORM_SIM_KERNEL_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/src/energies/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/solver/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/forming/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/distance/*.cpp)
set_property(SOURCE ${THERMOFORM_SIM_KERNEL_SOURCES} APPEND PROPERTY COMPILE_OPTIONS
  $<$<CONFIG:RelWithDebInfo,Release>:-O3>)

# sim's own tests reach past the API into the concern folders; nothing else may.
add_library(thermoform_sim_internals INTERFACE)
add_library(thermoform::sim_internals ALIAS thermoform_sim_internals)
target_include_directories(thermoform_sim_internals INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# cairo: figures/figure.hpp (the pictures' helpers) includes it, and the picture tests read PNGs back.
target_link_libraries(thermoform_sim_internals INTERFACE thermoform::sim fmt::fmt PkgConfig::CAIRO)

file(GLOB THERMOFORM_SIM_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
add_executable(thermoform-sim ${THERMOFORM_SIM_APP_SOURCES})
target_link_libraries(thermoform-sim PRIVATE thermoform::sim thermoform::warnings CLI11::CLI11 fmt::fmt
  nlohmann_json::nlohmann_json)
install(TARGETS thermoform-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Where default_config_dir() looks when THERMOFORM_CONFIG_DIR is unset. On its one source file only: a
# definition naming the source tree on every file made every object differ between checkouts, so no
# other checkout (a worktree, CI's clone) got a ccache hit for any sim object.
set_property(SOURCE src/profiles/profile_loader.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  THERMOFORM_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  THERMOFORM_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/thermoform/config")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/machines ${PROJECT_SOURCE_DIR}/config/materials
        DESTINATION ${CMAKE_INSTALL_DATADIR}/thermoform/config)

# A multifrontal factorisation measured against BlockLdlt (docs/notes/solver-speed.md, "The slope in
# flops"). Off by default: a measurement, not a part of the system.
option(THERMOFORM_MULTIFRONTAL_EXPERIMENT "Build multifrontal-against-block-ldlt" OFF)
if(THERMOFORM_MULTIFRONTAL_EXPERIMENT)
  add_executable(multifrontal-against-block-ldlt experiments/multifrontal_against_block_ldlt.cpp)
  target_link_libraries(multifrontal-against-block-ldlt PRIVATE thermoform::sim_internals thermoform::warnings)
endif()

# A measurement of a design choice against a library the project does not use
# (docs/notes/algebraic-multigrid.md). Off by default: it needs libhypre-dev, which tools/install-deps
# leaves out.
option(THERMOFORM_AMG_EXPERIMENT "Build amg-against-block-ldlt (needs libhypre-dev and MPI)" OFF)
if(THERMOFORM_AMG_EXPERIMENT)
  find_package(MPI REQUIRED COMPONENTS C)
  find_path(HYPRE_INCLUDE_DIR HYPRE.h PATH_SUFFIXES hypre REQUIRED)
  find_library(HYPRE_LIBRARY HYPRE REQUIRED)
  add_executable(amg-against-block-ldlt experiments/amg_against_block_ldlt.cpp)
  target_include_directories(amg-against-block-ldlt SYSTEM PRIVATE ${HYPRE_INCLUDE_DIR})
  # HYPRE.h includes mpi.h; the C API is all it uses, so not Open MPI's C++ bindings.
  target_compile_definitions(amg-against-block-ldlt PRIVATE OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
  target_link_libraries(amg-against-block-ldlt PRIVATE thermoform::sim_internals thermoform::warnings
    ${HYPRE_LIBRARY} MPI::MPI_C fmt::fmt)
endif()
