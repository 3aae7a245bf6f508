# A named value.
string key
string value
