# The run itself: written at the start (outcome: running) and at the end.
# outcome: success, failure, interrupted, error, running.
builtin_interfaces/Time stamp
string mission
string outcome
string detail
# Seconds of clock time since the run started.
float64 duration
