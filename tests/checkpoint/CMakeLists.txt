# Crash test of checkpoint saves (xsq_agent_save): ckpt_saver saves in a loop and is killed with
# kill -9 at random times by check_kill_save.py; the path must always hold the old or the new
# checkpoint, loadable (XSQ_TEST_KILLS kills, default 60). Needs only the Python standard library.
add_executable(ckpt_saver ckpt_saver.c)
target_link_libraries(ckpt_saver PRIVATE xsq::xsq)
target_compile_options(ckpt_saver PRIVATE ${XSQ_WARNINGS})
if(XSQ_PYTHON)
  add_test(NAME checkpoint.kill_save
    COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_kill_save.py $<TARGET_FILE:ckpt_saver>
            ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(checkpoint.kill_save PROPERTIES LABELS checkpoint TIMEOUT 300)
endif()
