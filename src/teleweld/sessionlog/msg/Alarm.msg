# A safety condition that started at header.stamp (raised once per occurrence).
std_msgs/Header header
string kind            # velocity-limit | acceleration-limit | workspace | input-lost | ...
string message         # what happened and what the cell did about it
