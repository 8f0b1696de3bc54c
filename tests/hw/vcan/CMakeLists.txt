# The real-kernel SocketCAN test: a QEMU guest runs atc_vcan_guest over vcan0.
atc_test_labels_skipped(_vcan_skipped vcan)
if(_vcan_skipped)
  return()
endif()
atc_add_tests_in_dir(DEPS atc::hw LABELS vcan LIGHT)

# The guest binary is linked statically so it runs in a bare initramfs. It is
# built from the hw sources (plus the one core source hw needs) without the
# build's sanitizers: ASan cannot link statically, and the guest only has to
# run in the VM (the host test itself keeps the sanitizers).
find_package(Threads REQUIRED)
file(GLOB _guest_hw_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/hw/src/*.cc)
# The Slicer live view is no part of the bus (it needs libOpenIGTLink and core's
# pipeline names), and the guest does not serve one.
list(FILTER _guest_hw_srcs EXCLUDE REGEX "/igtl_live_view\\.cc$")
add_executable(atc_vcan_guest vcan_guest_main.cc vcan_guest_atc_run.cc ${_guest_hw_srcs}
                              ${PROJECT_SOURCE_DIR}/core/src/common/error.cc)
set_target_properties(atc_vcan_guest PROPERTIES COMPILE_OPTIONS "" LINK_OPTIONS "")
target_include_directories(atc_vcan_guest PRIVATE ${PROJECT_SOURCE_DIR}/hw/include
                                                  ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(atc_vcan_guest PRIVATE Eigen3::Eigen Threads::Threads)
target_compile_options(atc_vcan_guest PRIVATE -O2)
target_link_options(atc_vcan_guest PRIVATE -static)
atc_target_warnings(atc_vcan_guest)

target_compile_definitions(hw_vcan_vcan_test PRIVATE ATC_VCAN_GUEST="$<TARGET_FILE:atc_vcan_guest>")
add_dependencies(hw_vcan_vcan_test atc_vcan_guest)
# Case atc_run_killed runs the real (dynamically linked) atc in the guest.
target_compile_definitions(hw_vcan_vcan_test PRIVATE ATC_VCAN_ATC="$<TARGET_FILE:atc>")
add_dependencies(hw_vcan_vcan_test atc)
