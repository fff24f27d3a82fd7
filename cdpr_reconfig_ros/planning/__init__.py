"""Reconfiguration plans (paper Sec. 4): transition configurations (:mod:`.transition`), cable
sequences at a pose (:mod:`.sequence`), moves along straight paths (:mod:`.motion`), the search
state (:mod:`.search`) and the planning call (:mod:`.planner`), reconfiguration poses chosen on a
grid (:mod:`.auto_pose`), a goal given as a pose (:mod:`.goal_pose`), the routes found
(:mod:`.routes`) and the plans they become (:mod:`.plans`)."""
