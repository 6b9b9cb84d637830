# hal/util: small freestanding helpers shared by firmware and host programs (header-only, no heap).
add_library(wmr_hal_util INTERFACE)
target_include_directories(wmr_hal_util INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_features(wmr_hal_util INTERFACE cxx_std_20)
# version.hpp reads the configure-time build identity (cmake/WmrVersion.cmake) from the build tree.
include(WmrVersion)
target_include_directories(wmr_hal_util INTERFACE ${PROJECT_BINARY_DIR}/generated)
