## reference (LIST, OUTDIR)
##
## Reference outputs of .fis engines under MATLAB's semantics, made with GNU Octave's
## fuzzy-logic-toolkit (0.4.6). LIST is a text file of lines `ENGINE.fis INPUTS.csv`; for each,
## OUTDIR/ENGINE.out.csv gets one row per input row: the outputs, at 17 significant digits. An
## engine the toolkit cannot read or evaluate prints `FAILED ENGINE.fis: why` and is skipped.
##
## The toolkit follows MATLAB in fuzzification, rule firing, implication and aggregation, but not
## in the last step (its centroid integrates with trapz, its bisector returns an index, it has no
## probor and no middle-of-the-range value). So this script takes from the toolkit:
##   Mamdani: the aggregated output set at the sample points (evalfis's 4th output), and
##   Sugeno:  each rule's output level and firing strength (evalfis's 3rd output),
## and computes the last step itself by MATLAB's definitions (defuzz.m, evalfis):
##   points   x = linspace (min, max, N), N = 101 or the file's `% qfi: resolution=N`
##   centroid sum (mu .* x) / sum (mu)
##   bisector the first x where cumsum (mu) >= sum (mu) / 2
##   mom      mean (x (mu == max (mu)))
##   som/lom  of x (mu == max (mu)), the one of smallest / largest abs (the first on ties)
##   wtaver   sum (w .* z) / sum (w) over the rules that conclude on the output
##   wtsum    sum (w .* z)
##   an empty set (all mu == 0, or all w == 0): (min + max) / 2
## Where that choice is decided by rounding -- for som, lom and mom, counting the points within
## 1e-12 of the maximum as maximising changes the result; for the bisector, moving the half by
## 1e-12 of the total does -- two correct implementations may differ by a step: such rows are
## listed in OUTDIR/ENGINE.ties.csv (written only when there are some) as `row, output, lo, hi`
## (1-based): any result in [lo, hi] is accepted there, the points within 1e-12 of the maximum
## spanning it (som, lom, mom), or the bisector's points with the half moved down and up.
## probor, which the toolkit lacks, is supplied as qfi_or_probor.m (rule connective) and
## qfi_agg_probor.m (aggregation), MATLAB's a + b - a b folded in order. Where no rule fires the
## toolkit's Sugeno path fails (its aggregated set is empty), so two probe rules per output are
## appended in memory (input 1 is, and is not, its first term: one of them fires); their columns
## are dropped before the last step.
function reference (list, outdir)
  pkg load fuzzy-logic-toolkit
  addpath (fileparts (mfilename ("fullpath")));
  fid = fopen (list, "r");
  while (true)
    line = fgetl (fid);
    if (! ischar (line))
      break;
    endif
    parts = strsplit (strtrim (line));
    if (numel (parts) < 2)
      continue;
    endif
    try
      run_one (parts{1}, parts{2}, outdir);
    catch err
      printf ("FAILED %s: %s\n", parts{1}, strrep (err.message, "\n", " "));
    end_try_catch
  endwhile
  fclose (fid);
endfunction

function run_one (fis_path, inputs_path, outdir)
  text = fileread (fis_path);
  tok = regexp (text, '% qfi: resolution=(\d+)', 'tokens', 'once');
  num_points = 101;
  if (! isempty (tok))
    num_points = str2double (tok{1});
  endif
  fis = readfis (fis_path);
  if (strcmp (fis.orMethod, "probor"))
    fis.orMethod = "qfi_or_probor";
  endif
  if (strcmp (fis.aggMethod, "probor"))
    fis.aggMethod = "qfi_agg_probor";
  endif
  X = dlmread (inputs_path, ",");
  num_rules = columns (fis.rule);
  num_outputs = columns (fis.output);
  mamdani = strcmp (fis.type, "mamdani");
  if (! mamdani)
    for j = 1 : num_outputs
      for negate = [1 -1]
        r = fis.rule(1);
        r.antecedent = zeros (1, columns (fis.input));
        r.antecedent(1) = negate;
        r.consequent = zeros (1, num_outputs);
        r.consequent(j) = 1;
        r.weight = 1;
        r.connection = 1;
        fis.rule(end + 1) = r;
      endfor
    endfor
  endif
  all_rules = columns (fis.rule);
  Y = zeros (rows (X), num_outputs);
  ties = [];
  for i = 1 : rows (X)
    if (mamdani)
      [~, ~, ~, fuzzy_output] = evalfis (X(i, :), fis, num_points);
    else
      [~, ~, rule_output] = evalfis (X(i, :), fis);
    endif
    for j = 1 : num_outputs
      range = fis.output(j).range;
      if (mamdani)
        x = linspace (range(1), range(2), num_points);
        mu = fuzzy_output(:, j)';
        [Y(i, j), alt] = last_step (x, mu, fis.defuzzMethod, range);
        if (! isempty (alt))
          ties = [ties; i j alt];
        endif
      else
        cols = (j - 1) * all_rules + (1 : num_rules);
        z = rule_output(1, cols);
        w = rule_output(2, cols);
        if (! any (w != 0))
          Y(i, j) = (range(1) + range(2)) / 2;
        elseif (strcmp (fis.defuzzMethod, "wtsum"))
          Y(i, j) = sum (w .* z);
        else
          Y(i, j) = sum (w .* z) / sum (w);
        endif
      endif
    endfor
  endfor
  [~, name] = fileparts (fis_path);
  out = fopen (fullfile (outdir, [name ".out.csv"]), "w");
  for i = 1 : rows (Y)
    fprintf (out, "%s\n", strjoin (arrayfun (@(v) sprintf ("%.17g", v), Y(i, :), "UniformOutput", false), ","));
  endfor
  fclose (out);
  if (! isempty (ties))
    dlmwrite (fullfile (outdir, [name ".ties.csv"]), ties, "precision", "%.17g");
  endif
endfunction

function [y, alt] = last_step (x, mu, method, range)
  alt = [];
  if (! any (mu > 0))
    y = (range(1) + range(2)) / 2;
    return;
  endif
  top = max (mu);
  near = 1e-12 * max (1, top);
  switch (method)
    case "centroid"
      y = sum (mu .* x) / sum (mu);
    case "bisector"
      k = find (cumsum (mu) >= sum (mu) / 2, 1);
      y = x(k);
      lo = find (cumsum (mu) >= sum (mu) / 2 * (1 - 1e-12), 1);
      hi = find (cumsum (mu) >= sum (mu) / 2 * (1 + 1e-12), 1);
      if (isempty (hi))
        hi = numel (x);
      endif
      if (lo != k || hi != k)
        alt = [x(lo) x(hi)];
      endif
    case "mom"
      y = mean (x(mu == max (mu)));
      if (abs (mean (x(mu >= top - near)) - y) > 1e-9)
        alt = [min(x(mu >= top - near)) max(x(mu >= top - near))];
      endif
    case {"som", "lom"}
      c = x(mu == max (mu));
      if (strcmp (method, "som"))
        [~, k] = min (abs (c));
      else
        [~, k] = max (abs (c));
      endif
      y = c(k);
      c = x(mu >= top - near);
      if (strcmp (method, "som"))
        [~, k] = min (abs (c));
      else
        [~, k] = max (abs (c));
      endif
      if (abs (c(k) - y) > 1e-9)
        alt = [min(c) max(c)];
      endif
    otherwise
      error ("reference: unknown defuzzification method %s", method);
  endswitch
endfunction
