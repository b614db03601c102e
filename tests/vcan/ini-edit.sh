# Sourced by the reload tests (guest_daemon, guest_systemd, guest_valgrind):
# edits of a config laid out like etc/gyrod.ini.

# ini_set_ch0_T FILE VALUE: [channel.0]'s T = VALUE, written back in place
# (the file keeps its inode, owner and mode: an installed config stays as
# installed).
ini_set_ch0_T() {
	awk -v v="$2" 'BEGIN{c=0} /^\[channel.0\]/{c=1} /^\[channel.1\]/{c=0}
		c && /^T = /{$0="T = " v} {print}' "$1" >"$1.new" &&
		cat "$1.new" >"$1" && rm -f "$1.new"
}
