find_package(ompl REQUIRED)
# OMPL is a private dependency: it appears only in .cc files of this module.
rebarcell_module(rebarcell_planning DEPS rebarcell_collision Threads::Threads)
if(TARGET rebarcell_planning AND NOT "${OMPL_INCLUDE_DIRS}" STREQUAL "")
  get_target_property(_type rebarcell_planning TYPE)
  if(NOT _type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(rebarcell_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
    # Link libompl itself only: its own dependencies (Boost serialization, filesystem, system)
    # are recorded in the shared library, and omplConfig.cmake names their -dev symlinks
    # (libboost_serialization.so, ...) that Debian installs only with the -dev packages.
    list(GET OMPL_LIBRARIES 0 _ompl_lib)
    target_link_libraries(rebarcell_planning PRIVATE ${_ompl_lib})
  endif()
endif()
