file(GLOB HSD_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(hsd_controller ${HSD_CONTROLLER_SOURCES})
target_include_directories(hsd_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hsd_controller PUBLIC hsd_model PRIVATE NLopt::nlopt Threads::Threads Eigen3::Eigen
  tomlplusplus::tomlplusplus)
# hsd export --format mat writes MAT-files with matio (libmatio-dev) where
# pkg-config finds it; without it that one format reports it is missing.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(MATIO IMPORTED_TARGET matio)
endif()
if(MATIO_FOUND)
  target_link_libraries(hsd_controller PRIVATE PkgConfig::MATIO)
  target_compile_definitions(hsd_controller PRIVATE HSD_HAVE_MATIO=1)
else()
  message(STATUS "hsd: matio not found; hsd export has no .mat format")
endif()
