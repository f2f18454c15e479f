"""Pixel-exact Breakout variations as gymnasium environments, and their vision system.

Importing this package registers every ``SchemaBreakout/<Name>-v0`` id.
"""

from schemalang.envs.registration import VARIANTS, make, register_all, resolve

register_all()

__all__ = ["VARIANTS", "make", "register_all", "resolve"]
