"""The project's model files (SDFormat, ``package.xml``), shipped as package
data and found with ``importlib.resources`` (``coopmanip.diagrams.station.station``)."""
