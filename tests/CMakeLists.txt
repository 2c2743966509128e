include(GoogleTest)
file(GLOB HSD_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(hsd_tests ${HSD_TEST_SOURCES} test_util.cc)
target_include_directories(hsd_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hsd_tests PRIVATE hsd_model GTest::gtest GTest::gtest_main)
foreach(lib hsd_controller hsd_identify)
  if(TARGET ${lib})
    target_link_libraries(hsd_tests PRIVATE ${lib})
  endif()
endforeach()
# The CLI tests run the real executable.
add_dependencies(hsd_tests hsd)
target_compile_definitions(hsd_tests PRIVATE
  HSD_BINARY="$<TARGET_FILE:hsd>"
  HSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(hsd_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The notebooks run headless against the freshly built hsd; a failing cell
# fails the test.
find_program(HSD_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
foreach(nb figure2)
  add_test(NAME notebook_${nb}
    COMMAND ${HSD_PYTHON3} -m nbconvert --to notebook --execute
            --ExecutePreprocessor.timeout=600
            --output-dir ${CMAKE_BINARY_DIR}/notebooks
            ${PROJECT_SOURCE_DIR}/notebooks/${nb}.ipynb
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/notebooks)
  set_tests_properties(notebook_${nb} PROPERTIES
    ENVIRONMENT "HSD_BIN=$<TARGET_FILE:hsd>;HSD_NOTEBOOK_OUT=${CMAKE_BINARY_DIR}/notebooks;PYDEVD_DISABLE_FILE_VALIDATION=1"
    TIMEOUT 900)
endforeach()
