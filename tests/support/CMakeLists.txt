# Support code shared by the test suites.

# The counting allocator (alloc_counter.hpp): replaces malloc & co. for the whole program, dynamic or
# fully static (WMR_STATIC), unlike forwarding to __libc_malloc, which pulls glibc's malloc.o into a
# static link (duplicate definitions). Any zero-heap test links it: wmr_test_alloc_counter (an object
# library, so its definitions are always linked in). No builtin knowledge of malloc & co. inside it, or
# GCC may turn malloc + memset inside calloc back into a call to calloc. Not with sanitizers (they own
# malloc).
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  add_library(wmr_test_alloc_counter OBJECT alloc_counter.cpp)
  target_include_directories(wmr_test_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(wmr_test_alloc_counter PRIVATE -fno-builtin)
  wmr_host_target(wmr_test_alloc_counter)
endif()
