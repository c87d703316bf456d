"""Planning the TCP path: OMPL spaces, validity and motion validators, the planner registry, objectives, IK to joint paths."""
