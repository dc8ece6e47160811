# How far the recorder has written, for lockstep flow control: a lockstep plant does not
# run more than its recorder window ahead of what the recorder has written, so that no
# sample can be overwritten in a keep-last queue before it reaches the bag.

# stamp = wall-clock time of publication
std_msgs/Header header
# Path of the bag being written.
string bag_path
# Topics being recorded and, per topic, the messages written to the bag so far.
string[] topics
uint64[] messages_written
# Per topic, the publishers the recorder's subscription is matched with: a lockstep plant
# starts only once its measurement and command topics have one each (a reader that matches
# a writer late misses what came before).
uint32[] publishers_matched
# Messages received but not written (e.g. the disk is full); > 0 means the bag is incomplete.
uint64 write_errors
# True once the recorder has stopped writing (closed the bag, or a write failed).
bool stopped
