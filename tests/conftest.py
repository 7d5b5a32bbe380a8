import os
import sys

# Tests import data_synth from the checkout (it also ships in the wheel).
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(__file__))
