# One named value, printed as text (parameters, blackboard entries, fault parameters).
string key
string value
