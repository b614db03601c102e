/*
 * gyr_journal.h - priorities on gyrod's stderr lines (sd-daemon(3)'s
 * "<N>" prefixes: <3> error, <4> warning, <5> notice, <6> info), so that
 * `journalctl -p warning` picks out the warnings.
 *
 * Messages carry their prefix in the text (GYR_LOG_WARN "gyrod: ...").
 * When stderr is the journal (JOURNAL_STREAM names stderr's device and
 * inode, as systemd sets it for StandardError=journal), the prefixes go
 * through and journald turns them into the priority.  Otherwise (a
 * terminal, a pipe, a file) gyr_journal_init puts a filter on stderr that
 * drops a "<N>" at the start of each line, so a user sees the same text as
 * before.
 */
#ifndef GYR_JOURNAL_H
#define GYR_JOURNAL_H

#include <stdbool.h>
#include <stddef.h>

#define GYR_LOG_ERR    "<3>"
#define GYR_LOG_WARN   "<4>"
#define GYR_LOG_NOTICE "<5>"
#define GYR_LOG_INFO   "<6>"

/* Is stderr the journal?  journal_stream: $JOURNAL_STREAM ("DEV:INODE"),
 * dev and ino: stderr's (fstat).  Pure. */
bool gyr_journal_is_stream(const char *journal_stream, unsigned long long dev,
			   unsigned long long ino);

/* Strip a "<N>" (N one digit 0..7) at the start of every line of
 * buf[0..len) into out (at least len bytes); *at_line_start carries the
 * state from one call to the next (true at the start).  Returns the bytes
 * written to out.  Pure. */
size_t gyr_journal_strip(const char *buf, size_t len, char *out, bool *at_line_start);

/* At start-up, before any thread: keep stderr as it is when it is the
 * journal, else replace it by the stripping filter over fd 2 (line
 * buffered).  Returns true when stderr is the journal. */
bool gyr_journal_init(void);

#endif
