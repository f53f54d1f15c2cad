## MATLAB's probor for a rule's connective: the probabilistic OR of the antecedents' degrees,
## a + b - a b folded left to right (the toolkit calls it with a row of degrees).
function y = qfi_or_probor (mus)
  y = mus(1);
  for k = 2 : numel (mus)
    y = y + mus(k) - y * mus(k);
  endfor
endfunction
