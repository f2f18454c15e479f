"""Pixel-exact Breakout variations as gymnasium environments, and their vision system."""
