# bench_kinematics also links KDL (Debian liborocos-kdl-dev) to compare our analytic IK with
# KDL's numerical ChainIkSolverPos_LMA on the same poses.
find_package(orocos_kdl QUIET)
if(TARGET bench_kinematics AND orocos_kdl_FOUND)
  target_include_directories(bench_kinematics SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(bench_kinematics PRIVATE ${orocos_kdl_LIBRARIES})
  target_compile_definitions(bench_kinematics PRIVATE REBARCELL_HAVE_KDL=1)
elseif(TARGET bench_kinematics)
  message(WARNING "orocos_kdl not found: bench_kinematics runs without the KDL comparison")
endif()
