# The library: geometry and model kernels (Eigen only) plus the thin Bullet adapter.
add_library(bullet_ext
  src/polyhedron.cpp
  src/polygon.cpp
  src/overlap3d.cpp
  src/prism_overlap.cpp
  src/overlap2d.cpp
  src/potential.cpp
  src/contact.cpp
  src/sphere_overlap.cpp
  src/tessellation.cpp
  src/mesh_solid.cpp
  src/obj_file.cpp
  src/bullet_shapes.cpp
  src/bullet_smooth_shapes.cpp
  src/bullet_mesh.cpp
  src/restitution.cpp
  src/contact_dynamics.cpp
  src/volume_algorithm.cpp
  src/compound_algorithm.cpp
  src/padded_broadphase.cpp
  src/world.cpp
  src/penetration.cpp
)
add_library(bullet_ext::bullet_ext ALIAS bullet_ext)
# Branches kept within 32-byte boundaries on x86-64 (GNU as). Since Intel's microcode fix for the
# jump-conditional-code erratum, a jump that crosses or ends on such a boundary leaves the
# decoded-instruction cache, so the kernels' speed changed with unrelated edits elsewhere in the
# binary: the same box-box kernel took 279 ns in one benchmark binary and 366 ns in another, and
# 285 ns in both with this option (README, "Kernel speed").
include(CheckCXXCompilerFlag)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  check_cxx_compiler_flag("-Wa,-mbranches-within-32B-boundaries" BULLET_EXT_HAVE_BRANCH_ALIGN)
  if(BULLET_EXT_HAVE_BRANCH_ALIGN)
    target_compile_options(bullet_ext PRIVATE "-Wa,-mbranches-within-32B-boundaries")
  endif()
endif()
# Convex decomposition of closed triangle meshes: Bullet's HACD (Debian libbullet-extras-dev).
find_library(BULLET_EXT_HACD_LIBRARY NAMES HACD-float64 HACD REQUIRED)
target_include_directories(bullet_ext PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(bullet_ext PUBLIC BT_USE_DOUBLE_PRECISION)
target_include_directories(bullet_ext SYSTEM PUBLIC ${BULLET_INCLUDE_DIRS})
target_link_libraries(bullet_ext PUBLIC Eigen3::Eigen ${BULLET_LINK_LIBRARIES}
                      PRIVATE ${BULLET_EXT_HACD_LIBRARY} $<BUILD_INTERFACE:bullet_ext_warnings>)
# Penetration depth (penetration.h): libccd (Debian libccd-dev, double precision), found by
# pkg-config in the top-level CMakeLists. Linked by its full paths, as HACD is, so that the
# exported package needs no imported target for it.
if(CCD_INCLUDE_DIRS)
  target_include_directories(bullet_ext SYSTEM PRIVATE ${CCD_INCLUDE_DIRS})
endif()
target_link_libraries(bullet_ext PRIVATE ${CCD_LINK_LIBRARIES})
# The force stage computes the pairs' overlaps in parallel with OpenMP when it is available.
find_package(OpenMP)
if(BULLET_EXT_OPENMP AND OpenMP_CXX_FOUND)
  target_link_libraries(bullet_ext PRIVATE OpenMP::OpenMP_CXX)
endif()
set_target_properties(bullet_ext PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME bullet_ext)

# Install rules and an exported package, for find_package(bullet_ext).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS bullet_ext EXPORT bullet_extTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/bullet_ext DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT bullet_extTargets NAMESPACE bullet_ext::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bullet_ext)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/bullet_extConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/bullet_extConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bullet_ext)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bullet_extConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bullet_extConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/bullet_extConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bullet_ext)
