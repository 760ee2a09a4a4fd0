"""The agents of the cooperative AUV control system: each is an .aop mind plus its Python actions."""
