rebarcell_module(rebarcell_geometry DEPS Eigen3::Eigen)
