"""The .reco language server (recospec lsp): see docs/editors.md."""
