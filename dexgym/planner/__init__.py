"""The sensitivity-analysis manipulation planner of seed 002 (chapter 4): the grasp NLP, its parametric
sensitivities and the planned manipulation as a sequence of grasps."""
