"""Cuts Ubuntu Light down to the characters the page can show and renames it as the Ubuntu Font
Licence asks of a modified version. Called by tools/fonts/subset.sh; arguments: SOURCE OUT."""
import sys

from fontTools import subset
from fontTools.ttLib import TTFont

# Latin (ASCII, Latin-1, Latin Extended-A: the names of people's files and trials), general
# punctuation (dashes, quotes, bullets, the ellipsis, single guillemets), the minus
# sign and the replacement character.
UNICODES = "U+0020-007E,U+00A0-017F,U+2010-2027,U+2030-203A,U+2212,U+FFFD"
# UFL 1.0, 2(c): a modified version that is not substantially changed keeps the name and adds
# "derivative X".
FAMILY = "Ubuntu Light derivative fallgen"
POSTSCRIPT = "UbuntuLight-derivative-fallgen"


def main(source, out):
    font = TTFont(source, recalcTimestamp=False)
    options = subset.Options()
    options.layout_features = ["*"]
    # egui's rasteriser (skrifa) auto-hints a font without TrueType instructions, and the
    # instructions are most of the file.
    options.hinting = False
    options.name_IDs = ["*"]
    options.recalc_timestamp = False
    sub = subset.Subsetter(options)
    sub.populate(unicodes=subset.parse_unicodes(UNICODES))
    sub.subset(font)
    names = font["name"]
    for rec in list(names.names):
        if rec.nameID in (1, 4, 16):
            names.setName(FAMILY, rec.nameID, rec.platformID, rec.platEncID, rec.langID)
        elif rec.nameID in (3, 6):
            names.setName(POSTSCRIPT, rec.nameID, rec.platformID, rec.platEncID, rec.langID)
        elif rec.nameID == 17:
            names.setName("Regular", rec.nameID, rec.platformID, rec.platEncID, rec.langID)
    font.save(out)


if __name__ == "__main__":
    main(*sys.argv[1:])
