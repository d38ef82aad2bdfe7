"""The node graph's tooling (bring-up, launch files, recorder, replay, introspection, swaps,
composition, Foxglove, soak) and the rrcsim command, which dispatches to the simulator, the
studies and the bags."""
