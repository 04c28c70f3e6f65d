"""hfsim: a JSBSim-backed flight-simulation harness for human-factors studies.

The pilot model, Monte Carlo campaigns and boundary analysis of Yang et al. (2014),
"Human factors quantification via boundary identification of flight performance margin".
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
