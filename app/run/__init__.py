"""``remp-app run``'s machinery: the percept-plan-act loop (:mod:`app.run.loop`), recovery
from faults, fault injection, the run directory and its resume, and the image-defined task."""
