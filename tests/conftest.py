import os
import sys

# tests run from a source checkout too (pip install -e . makes this a no-op)
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
