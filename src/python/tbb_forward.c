/* libtbb.so.12 of the Python package: no code, one DT_NEEDED on pxr-tbb's libtbb.so (see
 * CMakeLists.txt). */
typedef int celwater_tbb_forward_no_code;
