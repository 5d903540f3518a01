find_package(fcl REQUIRED)
find_package(ccd REQUIRED)
# FCL is a private dependency: it appears only in .cc files of this module.
rebarcell_module(rebarcell_collision DEPS rebarcell_kinematics PRIVATE_DEPS fcl ccd)
