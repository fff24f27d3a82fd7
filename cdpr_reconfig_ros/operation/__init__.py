"""The live cell seen from the planner: a winch-state message checked (:mod:`.state_input`) and
taken as the current state or not (:mod:`.state_intake`), the current state assessed
(:mod:`.current_state`), a request answered (:mod:`.request`), recovery after a fault
(:mod:`.recovery`), the provenance of plans (:mod:`.provenance`) and which plans a cell takes
(:mod:`.admission`)."""
