"""Read D_T, P_O and G_T (PDDL with the AGR extensions); errors carry file:line:col."""
