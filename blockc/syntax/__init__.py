"""Text to syntax trees: the grammar, the parser, the AST and the loading of files and imports.

In: .blk text (and YAML text, for scenarios, channel maps and table files). Out: `ast.SourceFile`
trees whose every node carries a `Span`, and located YAML nodes. The only package that touches
lark; nothing after it depends on lark.
"""
