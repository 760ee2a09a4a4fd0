"""Imported once by the local executor's fork server, before it forks the workers: the modules every
run imports and the language's parser, whose build is most of a first run's cold cost (about 0.7 s of
1.5 s for a short tank test), so each forked worker starts warm. Nothing here depends on a run — no
scenario, no seed — so the runs stay what they would be in a fresh process."""

import aop.agents.mapper  # noqa: F401  (the bundled agents' primitive actions)
import aop.agents.pilot  # noqa: F401
import aop.agents.sonar  # noqa: F401
import aop.scenario.runner  # noqa: F401
import aop.sweep.worker  # noqa: F401
from aop.lang.parser import warm_up

warm_up()
