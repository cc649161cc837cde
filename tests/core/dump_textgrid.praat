# Prints a TextGrid as Praat reads it, one line per tier and per interval or point:
#   tier NAME N            (interval tier, N intervals)   then   START END LABEL
#   points NAME N          (point tier, N points)          then   TIME LABEL
# Run headless: praat --run dump_textgrid.praat /abs/path/file.TextGrid
form Dump a TextGrid
  sentence file
endform
Read from file: file$
tiers = Get number of tiers
writeInfoLine: "tiers ", tiers
for t to tiers
  name$ = Get tier name: t
  interval = Is interval tier: t
  if interval
    n = Get number of intervals: t
    appendInfoLine: "tier ", name$, " ", n
    for i to n
      a = Get start time of interval: t, i
      b = Get end time of interval: t, i
      label$ = Get label of interval: t, i
      appendInfoLine: fixed$(a, 9), " ", fixed$(b, 9), " ", label$
    endfor
  else
    n = Get number of points: t
    appendInfoLine: "points ", name$, " ", n
    for i to n
      a = Get time of point: t, i
      label$ = Get label of point: t, i
      appendInfoLine: fixed$(a, 9), " ", label$
    endfor
  endif
endfor
