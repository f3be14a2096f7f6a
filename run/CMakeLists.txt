# One run: the loop over the step clock's events, the outputs it keeps (open, mark, cut back,
# commit), the run folder and run.json, signals and the terminal summary, and the session around a
# run (lock, resume check, folder, observers, exit code) that `shoal run` and `shoal resume` call.
add_library(shoal_run STATIC
  run.cpp
  run_folder.cpp
  run_outputs.cpp
  session.cpp
  signals.cpp
  summary.cpp
)
shoal_include_root(shoal_run run)
target_link_libraries(shoal_run PUBLIC shoal_io shoal_options)
