#!/usr/bin/env bash
# Start lcm-spy with the project's LCM types, so that every channel decodes.
#
#   scripts/lcm-spy.sh [--lcm-url URL]
#
# Debian's /usr/bin/lcm-spy passes -Xincgc, which Java 17 rejects
# ("Unrecognized option: -Xincgc"); this runs lcm.spy.Spy directly with
# lcm.jar, the project's types jar (built here with lcm-gen --java and javac)
# and jchart2d with its dependencies for the charts.
# Environment: BUILD (build dir, default build), LCM_DEFAULT_URL (as for LCM).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
make -s BUILD="$BUILD" lcm-jar >&2
cp="/usr/share/java/lcm.jar:$BUILD/gyrod-lcmtypes.jar"
for j in jchart2d jide-oss xmlgraphics-commons commons-io; do
	if [ -f "/usr/share/java/$j.jar" ]; then
		cp="$cp:/usr/share/java/$j.jar"
	else
		echo "lcm-spy.sh: /usr/share/java/$j.jar missing (charts need libjchart2d-java)" >&2
	fi
done
# (CLASSPATH_ONLY=1: print the class path and stop, for tests that run Spy
# in a JVM of their own.)
if [ -n "${CLASSPATH_ONLY:-}" ]; then
	echo "$cp"
	exit 0
fi
# jide-oss reaches into sun.swing; Java 17 needs that opened explicitly.
exec java -Djava.net.preferIPv4Stack=true -Xmx256m \
	--add-exports java.desktop/sun.swing=ALL-UNNAMED -cp "$cp" lcm.spy.Spy "$@"
