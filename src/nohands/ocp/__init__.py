"""Optimal control of hands-free riding: tasks, collocation problems, guesses, solving."""
from nohands.ocp.solve import Reporter, solve
from nohands.ocp.tasks import TASK_NAMES, load_task, make_task

__all__ = ["TASK_NAMES", "Reporter", "load_task", "make_task", "solve"]
