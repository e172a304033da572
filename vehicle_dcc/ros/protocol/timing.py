"""What a wait for answers may do at a given moment: the flags both timing modes' ``poll(now)`` return.

The plant's one step routine gathers the corners' answers in one loop for both timing modes; each
pass it asks the mode's object (:class:`.lockstep.LockstepTiming`, :class:`.realtime_clock.RealtimeClock`)
what is due at the time it read, and spins for at most ``spin_s(now)``.
"""
from __future__ import annotations

RESEND = 1       # re-send the step's samples (the keep-alive of a waiting plant)
CHECK_GRAPH = 2  # an answer is overdue: ask the graph whether its controller left
OVER = 4         # stop waiting for this step's answers
LOSE = 8         # ... and hold every corner still pending at null (a timeout)
TIMED_OUT = 16   # the logger showed no progress for its timeout (logger_pacing)
