# bipedlab_warnings(target): the project's warning set, errors when BIPEDLAB_WERROR is on
function(bipedlab_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion)
  if(BIPEDLAB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
