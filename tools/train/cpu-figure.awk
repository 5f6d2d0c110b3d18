# Reads /proc/stat's first line sampled every few seconds (scripts/train-weights) and writes an
# SVG of how busy all the cores were in each interval: the CPU-use figure of a training run.
#   awk -v step=5 -v title="..." -f tools/train/cpu-figure.awk samples > figure.svg
function busy_between(   i, d, t, idle) {
  t = 0; idle = 0
  for (i = 2; i <= NF; i++) { d = $i - prev[i]; t += d; if (i == 5 || i == 6) idle += d }
  return t > 0 ? 1 - idle / t : 0
}
{
  if (NR > 1) { n++; share[n] = busy_between() }
  for (i = 2; i <= NF; i++) prev[i] = $i
}
END {
  W = 640; H = 200; L = 48; R = 12; T = 28; B = 36
  w = W - L - R; h = H - T - B
  secs = n * step
  printf "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" font-family=\"sans-serif\" font-size=\"12\">\n", W, H, W, H
  printf "<rect width=\"%d\" height=\"%d\" fill=\"white\"/>\n", W, H
  printf "<text x=\"%d\" y=\"18\">%s</text>\n", L, title
  for (p = 0; p <= 100; p += 50) {
    y = T + h - h * p / 100
    printf "<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", L, y, L + w, y
    printf "<text x=\"%d\" y=\"%.1f\" text-anchor=\"end\">%d%%</text>\n", L - 6, y + 4, p
  }
  mins = secs / 60; tick = mins > 30 ? 10 : 5
  for (m = 0; m <= mins; m += tick) {
    x = L + (secs > 0 ? w * m * 60 / secs : 0)
    printf "<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">%d min</text>\n", x, T + h + 18, m
  }
  printf "<polyline fill=\"none\" stroke=\"#c0392b\" stroke-width=\"1.5\" points=\""
  for (k = 1; k <= n; k++) printf "%.1f,%.1f ", L + w * (k - 0.5) / (n > 0 ? n : 1), T + h - h * share[k]
  printf "\"/>\n</svg>\n"
}
