# PlatformIO runs this file to start SCons; the SCons it imports is the one
# pip installed next to platformio (pinned in requirements.txt).
import sys

import SCons.Script.Main

if __name__ == "__main__":
    sys.exit(SCons.Script.Main.main())
