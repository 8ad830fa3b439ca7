# A fault the fault plan injected.
builtin_interfaces/Time stamp
string fault
string target
soma_msgs/KeyValue[] params
string detail
