file(GLOB HSD_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(hsd_controller ${HSD_CONTROLLER_SOURCES})
target_include_directories(hsd_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hsd_controller PUBLIC hsd_model PRIVATE NLopt::nlopt Threads::Threads Eigen3::Eigen
  tomlplusplus::tomlplusplus)
