# mk/install.mk - `make install` / `make uninstall` (docs/daemon.md).
# Included by the main Makefile after BUILD and the `all` target exist.
#
#   make install                       into /usr/local
#   make install PREFIX=/usr           into /usr (config in /etc)
#   make install DESTDIR=/tmp/stage    staged (packaging): files under $(DESTDIR)$(PREFIX)
#   make uninstall [PREFIX=...] [DESTDIR=...]
#
# Installs gyrod, gyrosim, gyroctl into $(BINDIR); the systemd unit into
# $(UNITDIR) with its paths rewritten for BINDIR/SYSCONFDIR; the example
# configuration as $(SYSCONFDIR)/gyrod/gyrod.ini (never over an existing
# one: that stays, the new example goes beside it as gyrod.ini.example);
# docs/daemon.md into $(DOCDIR).  uninstall removes all of it except a
# configuration that differs from the example.

PREFIX     ?= /usr/local
BINDIR     ?= $(PREFIX)/bin
SYSCONFDIR ?= $(if $(filter /usr,$(PREFIX)),/etc,$(PREFIX)/etc)
UNITDIR    ?= $(PREFIX)/lib/systemd/system
DOCDIR     ?= $(PREFIX)/share/doc/gyrod
INSTALL    ?= install

INSTALL_PROGS := gyrod gyrosim gyroctl
GYROD_CONF    := $(DESTDIR)$(SYSCONFDIR)/gyrod/gyrod.ini

.PHONY: install uninstall
install: $(INSTALL_PROGS:%=$(BUILD)/%)
	$(INSTALL) -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(UNITDIR) $(DESTDIR)$(SYSCONFDIR)/gyrod \
		$(DESTDIR)$(DOCDIR)
	$(INSTALL) -m 0755 $(INSTALL_PROGS:%=$(BUILD)/%) $(DESTDIR)$(BINDIR)/
	sed -e 's|/usr/local/bin/|$(BINDIR)/|g' -e 's|/usr/local/etc/|$(SYSCONFDIR)/|g' \
		-e 's|/usr/local/share/doc/gyrod/|$(DOCDIR)/|g' \
		systemd/gyrod.service >$(DESTDIR)$(UNITDIR)/gyrod.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/gyrod.service
	@if [ -e $(GYROD_CONF) ] && ! cmp -s etc/gyrod.ini $(GYROD_CONF); then \
		echo "$(GYROD_CONF) exists and differs: kept; example as gyrod.ini.example"; \
		$(INSTALL) -m 0644 etc/gyrod.ini $(GYROD_CONF).example; \
	else \
		echo "$(INSTALL) -m 0644 etc/gyrod.ini $(GYROD_CONF)"; \
		$(INSTALL) -m 0644 etc/gyrod.ini $(GYROD_CONF); \
	fi
	$(INSTALL) -m 0644 docs/daemon.md $(DESTDIR)$(DOCDIR)/daemon.md

uninstall:
	rm -f $(INSTALL_PROGS:%=$(DESTDIR)$(BINDIR)/%) $(DESTDIR)$(UNITDIR)/gyrod.service \
		$(GYROD_CONF).example $(DESTDIR)$(DOCDIR)/daemon.md
	@if [ -e $(GYROD_CONF) ] && ! cmp -s etc/gyrod.ini $(GYROD_CONF); then \
		echo "$(GYROD_CONF) differs from the example: kept"; \
	else \
		rm -f $(GYROD_CONF); \
	fi
	-rmdir $(DESTDIR)$(SYSCONFDIR)/gyrod $(DESTDIR)$(DOCDIR) 2>/dev/null
