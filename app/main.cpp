int main() { return 1; }  // placeholder, app owner
