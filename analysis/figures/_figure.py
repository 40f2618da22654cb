"""Imported first by every figure script: puts analysis/ on sys.path (scripts run from anywhere)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
