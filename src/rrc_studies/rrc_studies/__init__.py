"""The studies on the headless simulator: the model's stated facts, the Chapter 3 analysis (each
joint alone, the torque loops), identification from a run or a bag, the thesis's findings
reproduced and their robustness, sweeps on Dask, the swap survey and the speed figures; no ROS
graph."""
