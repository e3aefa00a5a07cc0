# canopy_allocation_counter: the one replacement of operator new and malloc that the
# allocation tests and canopy_bench_vio link to count heap allocations (allocation_counter.h;
# inactive under the sanitizers). A static library whose one object file also defines the
# counting functions: an executable that calls them always links the replacement.
add_library(canopy_allocation_counter STATIC allocation_counter.cc)
target_include_directories(canopy_allocation_counter PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(canopy_allocation_counter PUBLIC cxx_std_17)  # (clang's default is C++14)
# GCC 12 cannot see that operator new's malloc and operator delete's free match and warns
# (-Wmismatched-new-delete) where it inlines them.
target_compile_options(canopy_allocation_counter PRIVATE
                       $<$<CXX_COMPILER_ID:GNU>:-Wno-mismatched-new-delete>)
target_link_libraries(canopy_allocation_counter PRIVATE canopy_warnings)
