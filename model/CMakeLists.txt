file(GLOB HSD_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(hsd_model ${HSD_MODEL_SOURCES})
target_include_directories(hsd_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src
                                             ${FCCP_INCLUDE_DIR})
target_link_libraries(hsd_model
  PUBLIC SUNDIALS::cvodes_shared SUNDIALS::nvecserial_shared
         SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared
         nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus OpenSSL::Crypto Threads::Threads)
