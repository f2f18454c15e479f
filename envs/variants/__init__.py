"""The Breakout variations, one family per module."""
