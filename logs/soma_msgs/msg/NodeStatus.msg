# One node changed status. Status values: IDLE, RUNNING, SUCCESS, FAILURE.
builtin_interfaces/Time stamp
uint32 node_id
string path
string old_status
string new_status
