# calica_net: CaLiCaNet (libtorch), label generation, training, inference, tracker.
# Not built yet: see issue 5. The library exists so the layer order holds.
add_library(calica_net INTERFACE)
target_link_libraries(calica_net INTERFACE calica_core)
