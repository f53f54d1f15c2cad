//! The documented maxima of what qfi reads or is asked to do. Each is checked before anything
//! is allocated or run, and a value over it is refused with one line naming the limit (exit 2
//! on the command line) — never a stack overflow, an abort on allocation or a run of hours.
//! They sit far above anything the paper's controllers or fuzzylite's examples need.

/// Samples an integral defuzzifier takes (fuzzylite's default is 100; a million cost 8 MB and
/// a few milliseconds per evaluation).
pub const MAX_RESOLUTION: usize = 1_000_000;

/// Propositions in one rule's antecedent (the paper's rules have three; a tree of this depth
/// evaluates and drops well within a thread's stack).
pub const MAX_PROPOSITIONS: usize = 256;

/// Depth of parentheses in a rule or a `Function` formula.
pub const MAX_NESTING: usize = 64;

/// Tokens (numbers, names, operators, parentheses) in a `Function` formula.
pub const MAX_FORMULA_TOKENS: usize = 1024;
