"""The plant and the offline loop: Plant (bounds, clamps, fallback), simulate(), a Run's signals.

A regular package (not a namespace one), so that setuptools' find_packages installs it.
"""
