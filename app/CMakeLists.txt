file(GLOB HSD_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(hsd ${HSD_APP_SOURCES})
target_link_libraries(hsd PRIVATE hsd_model CLI11::CLI11)
foreach(lib hsd_controller hsd_identify)
  if(TARGET ${lib})
    target_link_libraries(hsd PRIVATE ${lib})
  endif()
endforeach()
# hsd calibrate draws its pictures with the source tree's plotting script
# unless HSD_PLOT_SCRIPT says otherwise at run time.
target_compile_definitions(hsd PRIVATE
  HSD_PLOT_SCRIPT_DEFAULT="${PROJECT_SOURCE_DIR}/tools/plot.py")
