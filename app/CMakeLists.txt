# The commands are a library, hsd_cli, so the Python module (python/) turns
# its arguments into the same option structs with the same functions.
file(GLOB HSD_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM HSD_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(hsd_cli STATIC ${HSD_APP_SOURCES})
target_include_directories(hsd_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hsd_cli PUBLIC hsd_model CLI11::CLI11)
foreach(lib hsd_controller hsd_identify)
  if(TARGET ${lib})
    target_link_libraries(hsd_cli PUBLIC ${lib})
  endif()
endforeach()
add_executable(hsd main.cc)
target_link_libraries(hsd PRIVATE hsd_cli)
# hsd calibrate draws its pictures with tools/plot.py, installed beside the
# binary as <prefix>/share/hsd/plot.py; the app finds it relative to its own
# executable, then in this source tree (a binary run from the build tree),
# unless HSD_PLOT_SCRIPT says otherwise at run time.
include(GNUInstallDirs)
file(RELATIVE_PATH HSD_PLOT_SCRIPT_FROM_BINDIR "${CMAKE_INSTALL_FULL_BINDIR}"
     "${CMAKE_INSTALL_FULL_DATADIR}/hsd/plot.py")
target_compile_definitions(hsd_cli PRIVATE
  HSD_PLOT_SCRIPT_FROM_BINDIR="${HSD_PLOT_SCRIPT_FROM_BINDIR}"
  HSD_PLOT_SCRIPT_SOURCE="${PROJECT_SOURCE_DIR}/tools/plot.py")
install(TARGETS hsd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/plot.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/hsd)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/model.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
