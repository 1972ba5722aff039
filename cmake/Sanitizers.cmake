# sanitizer builds, applied to every target of the tree
if(BIPEDLAB_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
elseif(BIPEDLAB_SANITIZE STREQUAL "thread")
  # -Wno-tsan: GCC warns that TSan ignores the std::atomic_thread_fence Asio uses
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  add_link_options(-fsanitize=thread)
elseif(NOT BIPEDLAB_SANITIZE STREQUAL "")
  message(FATAL_ERROR "BIPEDLAB_SANITIZE must be '', 'address' or 'thread', not '${BIPEDLAB_SANITIZE}'")
endif()
