# The simulation: the state and its column registry, the backend seam and the CPU backend, the
# fixed order of a navigation step, the step clock, the initial state, the metrics, the state hash.
add_library(shoal_sim STATIC
  backend.cpp
  cpu_backend.cpp
  fleet_state.cpp
  frame.cpp
  grid_buffers.cpp
  initial_state.cpp
  memory_estimate.cpp
  metrics.cpp
  navigator.cpp
  output_schema.cpp
  row_snapshot.cpp
  simulation.cpp
  state_hash.cpp
  step_clock.cpp
  substeps.cpp
)
shoal_include_root(shoal_sim sim)
target_link_libraries(shoal_sim PUBLIC shoal_scene shoal_options)
