"""The embedded default synthetic Robobarista dataset.

``generate(SynthConfig())`` builds a dataset shaped like the real one (116
objects, 249 parts, 250 instructions in 155 manuals, 1225 crowd demonstrations
from 71 workers, 5 folds by object): procedural appliance parts scanned by a
simulated Kinect, free-form English manuals, expert demonstrations from the
true kinematics, and noisy crowd demonstrations from workers of varying skill.
"""

from robobarista_core.synth.config import SynthConfig
from robobarista_core.synth.generator import generate

__all__ = ["SynthConfig", "generate"]
