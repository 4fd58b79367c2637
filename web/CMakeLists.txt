# thermoform::web: the operator's dashboard, a separate process that bridges a browser (HTTP/1.1 and a
# WebSocket at /ws, Boost.Beast) to thermoformd's Unix socket. Depends on base and protocol only: it
# speaks to the daemon through its socket, never through daemon_core.
#
# Boost.Beast needs Boost.Asio (it cannot run on the daemon's standalone Asio), so this component uses
# Boost's Asio and is the only one that does. Beast comes from libboost1.74-dev, which libboost-dev (and
# CGAL) already install: libboost1.81-dev conflicts with 1.74-dev and would remove CGAL's Boost.
find_package(Boost 1.74 REQUIRED)
file(GLOB THERMOFORM_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_web ${THERMOFORM_WEB_SOURCES})
add_library(thermoform::web ALIAS thermoform_web)
target_include_directories(thermoform_web PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_web PUBLIC BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
target_link_libraries(thermoform_web
  PUBLIC thermoform::base thermoform::protocol nlohmann_json::nlohmann_json Boost::headers Threads::Threads
  PRIVATE thermoform::warnings fmt::fmt spdlog::spdlog)

add_executable(thermoform-web apps/thermoform_web_main.cpp)
target_compile_definitions(thermoform-web PRIVATE
  THERMOFORM_WEB_DEFAULT_PAGE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/thermoform/web"
  THERMOFORM_WEB_SOURCE_PAGE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/page")
target_link_libraries(thermoform-web PRIVATE thermoform::web thermoform::warnings CLI11::CLI11 fmt::fmt
                                             spdlog::spdlog)

install(TARGETS thermoform-web RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/page/ DESTINATION ${CMAKE_INSTALL_DATADIR}/thermoform/web)
file(READ ${PROJECT_SOURCE_DIR}/systemd/thermoform-web.service THERMOFORM_WEB_UNIT)
string(REPLACE "/usr/local/bin" "${CMAKE_INSTALL_FULL_BINDIR}" THERMOFORM_WEB_UNIT "${THERMOFORM_WEB_UNIT}")
string(REPLACE "/usr/local/share/thermoform/web" "${CMAKE_INSTALL_FULL_DATADIR}/thermoform/web" THERMOFORM_WEB_UNIT
       "${THERMOFORM_WEB_UNIT}")
string(REPLACE "/usr/local/share/doc/thermoform" "${CMAKE_INSTALL_FULL_DOCDIR}" THERMOFORM_WEB_UNIT
       "${THERMOFORM_WEB_UNIT}")
string(REPLACE "/usr/local/etc/thermoform" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/thermoform" THERMOFORM_WEB_UNIT
       "${THERMOFORM_WEB_UNIT}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/thermoform-web.service "${THERMOFORM_WEB_UNIT}")
# The unit reads web.json from sysconfdir; its page_dir follows the install prefix.
file(READ ${PROJECT_SOURCE_DIR}/config/web.json THERMOFORM_WEB_CONFIG)
string(REPLACE "/usr/local/share/thermoform/web" "${CMAKE_INSTALL_FULL_DATADIR}/thermoform/web" THERMOFORM_WEB_CONFIG
       "${THERMOFORM_WEB_CONFIG}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/web.json "${THERMOFORM_WEB_CONFIG}")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/web.json DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/thermoform)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/systemd/thermoform-web.service
             ${PROJECT_SOURCE_DIR}/config/web.json)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/thermoform-web.service DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/thermoform-web.sysusers DESTINATION lib/sysusers.d
        RENAME thermoform-web.conf)
install(FILES ${PROJECT_SOURCE_DIR}/docs/web.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
