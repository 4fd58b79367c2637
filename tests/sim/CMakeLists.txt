# The slow cases are whole simulations on two threads each: two of them at once on a 2-core machine
# take each other's cores and double both times, so they run one at a time, beside the other tests.
thermoform_component_tests(sim LIBS thermoform::sim_internals SLOW_RESOURCE_LOCK sheet-simulation)
# The model-format tests write their inputs with the libraries the readers use: tinygltf, and lib3mf
# (its headers on the one support file, as in sim/).
set_source_files_properties(support/threemf_models.cpp PROPERTIES COMPILE_OPTIONS "-isystem;${LIB3MF_INCLUDE_DIR}")
foreach(binary test_sim_unit test_sim_slow)
  target_link_libraries(${binary} PRIVATE TinyGLTF::TinyGLTF ${LIB3MF_LIBRARY})
endforeach()
