# Every C and C++ source is clang-formatted (the root .clang-format).
add_test(NAME style.clang_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(style.clang_format PROPERTIES LABELS style TIMEOUT 120)
