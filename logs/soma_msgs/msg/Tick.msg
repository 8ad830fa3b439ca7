# The root was ticked once; status is the root's result.
builtin_interfaces/Time stamp
uint64 tick
string status
