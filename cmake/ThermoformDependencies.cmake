# Every dependency comes from a Debian 12 package (tools/install-deps);
# nothing is downloaded at configure or build time.
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
# OpenMesh ships unnamespaced targets and no version file.
find_package(OpenMesh CONFIG REQUIRED)
# CGAL 5.5 is header-only: keep its includes in few translation units of sim/.
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(TIFF REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# lib3mf 1.8 (lib3mf-dev) writes the fabrication kit's kit.3mf. Its headers go to the one source that
# includes them (sim/CMakeLists.txt), not to every translation unit of sim. Found directly rather than
# through lib3MF.pc, whose "-lzip -lz" are for static linking and would need libzip-dev as well.
find_path(LIB3MF_INCLUDE_DIR Model/COM/NMR_DLLInterfaces.h PATH_SUFFIXES lib3mf REQUIRED)
find_library(LIB3MF_LIBRARY NAMES 3MF REQUIRED)
# METIS 5 (libmetis-dev): nested dissection of the sheet's vertex graph for the block factorisation.
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY NAMES metis REQUIRED)
# Little CMS (liblcms2-dev): sRGB -> Lab and CIEDE2000 for the predicted colour error.
pkg_check_modules(LCMS2 REQUIRED IMPORTED_TARGET lcms2)
# tinygltf (libtinygltf-dev): Debian ships it as a shared library, so no TINYGLTF_IMPLEMENTATION here.
find_package(TinyGLTF CONFIG REQUIRED)
# Mesa's off-screen OpenGL (libosmesa6-dev, llvmpipe): the rendered preview, headless.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(GPIODCXX REQUIRED IMPORTED_TARGET libgpiodcxx)
pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# Standalone Asio is header-only and has no CMake config in Debian.
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
add_library(thermoform_asio INTERFACE)
add_library(thermoform::asio ALIAS thermoform_asio)
target_include_directories(thermoform_asio SYSTEM INTERFACE ${ASIO_INCLUDE_DIR})
# ASIO_DISABLE_STD_ALIGNED_ALLOC: Asio decides between std::aligned_alloc/free and operator new/delete
# for its handler memory from a libstdc++ macro; a file that includes Asio before any standard header
# (daemon.hpp) decides otherwise than one that does not, and memory allocated in one is freed in the
# other (ASan: alloc-dealloc-mismatch). One fixed choice for every file.
target_compile_definitions(thermoform_asio INTERFACE ASIO_STANDALONE ASIO_NO_DEPRECATED ASIO_DISABLE_STD_ALIGNED_ALLOC)
target_link_libraries(thermoform_asio INTERFACE Threads::Threads)

if(THERMOFORM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
