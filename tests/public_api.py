"""The modules whose ``__all__`` is the public API (checked for docstrings and API reference pages)."""

MODULES = ["sampledata", "sampledata.scaling", "sampledata.search", "sampledata.validation", "sampledata.options",
           "sampledata.lmi.dense", "sampledata.lmi.stein", "traffic", "traffic.studies", "traffic.plots",
           "traffic.cli", "traffic.waves", "traffic.timing_study", "traffic.drivers",
           "traffic.mixed_study", "traffic.hold_designs", "traffic.safety", "traffic.safety_study",
           "traffic.sweep", "traffic.tables", "traffic.reproduce", "traffic.presets", "traffic.sumo",
           "traffic.sumo_study", "traffic.instructions", "traffic.as_they_are",
           "traffic.onramp"]
